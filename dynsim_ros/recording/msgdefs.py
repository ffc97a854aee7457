"""
ROS 2 message definitions for ``ros2msg`` schemas, from the ament index (ROS-free).

:func:`message_definition` gives a type's ``.msg`` text followed, for each
nested type once, by a line of 80 ``=``, ``MSG: <pkg>/<Type>`` and its text,
as ``ros2 bag record`` fills MCAP schemas; the files are read from
``share/<pkg>/msg/`` under ``$AMENT_PREFIX_PATH``.  :func:`type_hash` gives
the ``RIHS01_`` hash from the type's ``.json`` description.
"""

import json
import os
import pathlib
import re

#: Separator line between the definitions of a ``ros2msg`` schema.
SEPARATOR = '=' * 80

#: Field types that are not messages.
PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))


class DefinitionError(LookupError):
    """A message type whose ``.msg`` file is not in the ament index."""


def split_type(type_name):
    """
    Return ``(package, name)`` of ``pkg/msg/Name`` or ``pkg/Name``.

    Raises
    ------
    DefinitionError
        For a name of another form.

    """
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise DefinitionError(f"'{type_name}' is not a message type name (pkg/msg/Name)")


def _prefixes():
    """Return the ament prefixes from ``$AMENT_PREFIX_PATH``."""
    return [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def _find(package, name, suffix, prefixes):
    """Return the path of ``share/<package>/msg/<name><suffix>`` in the first prefix with it."""
    for prefix in prefixes:
        path = pathlib.Path(prefix) / 'share' / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    raise DefinitionError(f'no {package}/msg/{name}{suffix} under AMENT_PREFIX_PATH '
                          f"({os.pathsep.join(prefixes) or 'unset'})")


def _dependencies(package, text):
    """Return the message types a ``.msg`` text uses, as ``pkg/Name``, in order."""
    out = []
    for line in text.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) < 2 or '=' in tokens[1] or (len(tokens) > 2 and tokens[2][0] == '='):
            continue  # blank, or a constant (always of a primitive type)
        kind = re.split(r'[\[<]', tokens[0], maxsplit=1)[0]
        if kind in PRIMITIVES:
            continue
        if kind == 'Header':
            kind = 'std_msgs/Header'
        elif '/' not in kind:
            kind = f'{package}/{kind}'
        out.append(kind)
    return out


def message_definition(type_name, prefixes=None):
    """
    Return the ``ros2msg`` definition of a message type with its nested types.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Name``, e.g. ``sensor_msgs/msg/JointState``.
    prefixes : sequence of str, optional
        Ament prefixes to search (default ``$AMENT_PREFIX_PATH``).

    Raises
    ------
    DefinitionError
        When a ``.msg`` file is not found.

    """
    prefixes = list(prefixes) if prefixes is not None else _prefixes()
    package, name = split_type(type_name)
    text = _find(package, name, '.msg', prefixes).read_text()
    parts = [text.rstrip('\n')]
    seen = {f'{package}/{name}'}
    todo = _dependencies(package, text)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_package, dep_name = split_type(dep)
        dep_text = _find(dep_package, dep_name, '.msg', prefixes).read_text()
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{dep_text.rstrip()}')
        todo += _dependencies(dep_package, dep_text)
    return '\n'.join(parts) + '\n'


def type_hash(type_name, prefixes=None):
    """
    Return the type's ``RIHS01_...`` hash from its ``.json`` description, or ``''``.

    The hash is what rosbag2 stores as ``type_description_hash``; an empty
    string when the description is not installed.
    """
    prefixes = list(prefixes) if prefixes is not None else _prefixes()
    package, name = split_type(type_name)
    try:
        data = json.loads(_find(package, name, '.json', prefixes).read_text())
    except (DefinitionError, OSError, ValueError):
        return ''
    wanted = f'{package}/msg/{name}'
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''
