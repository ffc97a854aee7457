"""
ROS 2 parameter files (YAML) and ``NAME=VALUE`` overrides, read without ROS.

A ROS 2 parameters file maps node names to ``ros__parameters`` blocks::

    /**:
      ros__parameters:
        use_sim_time: false
    /sim/tank_plant:
      ros__parameters:
        area: 0.93
        integrator: rk4

Node names may be fully qualified (``/ns/node``), relative (``node``),
nested by namespace (``ns: {node: {ros__parameters: ...}}``) or contain
wildcards: ``*`` matches within one name token, ``**`` any number of tokens
(``/**`` is every node).  A mapping inside ``ros__parameters`` stands for
dotted names (``a: {b: 1}`` is ``a.b = 1``).

Scalars are typed as rcl types them, not as YAML 1.1 would: a quoted
scalar is a string; an unquoted one is a bool when spelled ``true``/``yes``/
``on``/``y`` (or ``false``/``no``/``off``/``n``, in lower, Capitalised or
UPPER case), else an integer when C's ``strtol`` (base 0: ``0x1F``, ``010``
octal) reads it whole within 64 bits, else a float when ``strtod`` does
(``1e-3``, ``1.``, ``inf``, ``nan``, ``.inf``, ``0x1p3``), else a string
(``null``, ``~``, ``1_000``, ``2001-12-14``, ``1:30``, ``1e400``).  An empty
unquoted value is None.  YAML tags are ignored as rcl ignores them, but for
``!!str``: launch_ros writes lists as ``!!python/tuple [...]``, read here
as the plain list.  Mapping keys are names (strings).

Every problem with a file is a :class:`ParamFileError` whose one-line
message names the file, the line when known, and what is expected.
"""

import math
import re

import yaml

#: What a parameters file must look like, for error messages.
EXPECTED = 'expected a ROS 2 parameters file: NODE_NAME: {ros__parameters: {NAME: VALUE, ...}}'

_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$')


class ParamFileError(ValueError):
    """A parameters file that cannot be used; the message says why."""


_STR_TAG = 'tag:yaml.org,2002:str'
_NULL_TAG = 'tag:yaml.org,2002:null'
#: Tag of an unquoted scalar, typed by :func:`rcl_scalar`.
_RCL_TAG = 'tag:dynsim_ros,2026:rcl-scalar'

_TRUE = frozenset('Y y yes Yes YES true True TRUE on On ON'.split())
_FALSE = frozenset('N n no No NO false False FALSE off Off OFF'.split())
# What C's strtol (base 0) and strtod read whole, after leading white space.
_STRTOL = re.compile(r'\s*([-+]?)(?:0[xX]([0-9a-fA-F]+)|(0[0-7]*)|([1-9][0-9]*))')
_STRTOD = re.compile(r"""\s*[-+]?(?:
    (?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
  | 0[xX](?:[0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)(?:[pP][-+]?[0-9]+)?
  | [iI][nN][fF](?:[iI][nN][iI][tT][yY])?
  | [nN][aA][nN](?:\([0-9A-Za-z_]*\))?)""", re.X)
_YAML_SPECIALS = {f'{sign}.{word}': float(f'{sign}{word[:3]}')
                  for sign in ('', '+', '-') for word in ('inf', 'Inf', 'INF')}
_YAML_SPECIALS.update({f'.{word}': float('nan') for word in ('nan', 'NaN', 'NAN')})
_INT64 = 2 ** 63


def _strtod(text):
    """Return the float C's strtod reads from all of ``text``, or None (also on ERANGE)."""
    if not _STRTOD.fullmatch(text):
        return None
    body = text.strip()
    sign = -1.0 if body.startswith('-') else 1.0
    digits = body.lstrip('+-')
    if digits[:2] in ('0x', '0X'):
        hex_digits = digits[2:].lower()
        try:
            value = float.fromhex(hex_digits if 'p' in hex_digits else hex_digits + 'p0')
        except OverflowError:
            return None                                 # overflow: ERANGE
        mantissa, nonzero = hex_digits.split('p')[0], '123456789abcdef'
    elif digits[:3].lower() == 'nan':
        return float('nan')
    else:
        value = float(digits)
        mantissa, nonzero = digits.lower().split('e')[0], '123456789'
    if math.isinf(value) and not digits[:1].isalpha():
        return None                                     # overflow: ERANGE
    if value == 0.0 and any(c in nonzero for c in mantissa):
        return None                                     # underflow to zero: ERANGE
    return sign * value


def rcl_scalar(text: str):
    """
    Return an unquoted scalar's value as rcl's parameter parser types it.

    ``True``/``False`` for its bool spellings, an ``int`` for what ``strtol``
    (base 0) reads whole in 64 bits, a ``float`` for what ``strtod`` reads
    whole (and YAML's ``.inf``/``.nan`` spellings), else ``text`` itself.
    """
    if text in _TRUE or text in _FALSE:
        return text in _TRUE
    match = _STRTOL.fullmatch(text)
    if match:
        sign, hexa, octal, decimal = match.groups()
        value = int(hexa, 16) if hexa else int(octal, 8) if octal else int(decimal)
        value = -value if sign == '-' else value
        if -_INT64 <= value < _INT64:
            return value
    if text in _YAML_SPECIALS:
        return _YAML_SPECIALS[text]
    value = _strtod(text)
    return text if value is None else value


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that types scalars and ignores tags as rcl does."""

    def compose_scalar_node(self, anchor):
        """Compose a scalar: quoted or ``!!str`` is a string, else typed as rcl types it."""
        explicit_str = self.peek_event().tag == _STR_TAG
        node = super().compose_scalar_node(anchor)
        if explicit_str or node.style in ("'", '"'):
            node.tag = _STR_TAG
        else:
            node.tag = _NULL_TAG if node.value == '' else _RCL_TAG
        return node

    def compose_node(self, parent, index):
        """Compose a node, tags of sequences and mappings ignored; keys are strings."""
        node = super().compose_node(parent, index)
        if isinstance(node, yaml.SequenceNode):
            node.tag = self.DEFAULT_SEQUENCE_TAG
        elif isinstance(node, yaml.MappingNode):
            node.tag = self.DEFAULT_MAPPING_TAG
            for key, _ in node.value:
                if isinstance(key, yaml.ScalarNode) and key.tag == _RCL_TAG:
                    key.tag = _STR_TAG
        return node


_Loader.add_constructor(_RCL_TAG, lambda loader, node: rcl_scalar(node.value))


def _one_line(text):
    """Return ``text`` with all whitespace runs (newlines too) made single spaces."""
    return ' '.join(str(text).split())


def _yaml_problem(err):
    """Return ``(line, column, problem)`` of a YAML error; line and column may be None."""
    mark = getattr(err, 'problem_mark', None)
    problem = getattr(err, 'problem', None) or getattr(err, 'context', None) or str(err)
    if mark is None:
        return None, None, _one_line(problem)
    return mark.line + 1, mark.column + 1, _one_line(problem)


def _flatten(params, prefix, out):
    """Store nested mappings of ``params`` in ``out`` under dotted names."""
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            _flatten(value, name + '.', out)
        else:
            out[name] = value
    return out


def _walk(mapping, prefix, blocks, path):
    """Collect ``(node_name, parameters)`` blocks from a (namespace) mapping."""
    for key, value in mapping.items():
        key = str(key)
        if key == 'ros__parameters':
            raise ParamFileError(
                f"params file '{path}': 'ros__parameters' must be under a node name; "
                + EXPECTED)
        name = f"{prefix.rstrip('/')}/{key.lstrip('/')}" if prefix else key
        if not isinstance(value, dict):
            continue
        if 'ros__parameters' in value:
            params = value['ros__parameters']
            if params is None:
                params = {}
            if not isinstance(params, dict):
                raise ParamFileError(
                    f"params file '{path}': the ros__parameters of '{name}' are not a "
                    f'mapping of NAME: VALUE (got {params!r}); ' + EXPECTED)
            blocks.append((name, _flatten(params, '', {})))
        _walk({k: v for k, v in value.items() if k != 'ros__parameters'}, name, blocks, path)
    return blocks


def read_yaml(path):
    """
    Return the YAML document of the file ``path``, read as rcl reads parameter files.

    Raises
    ------
    ParamFileError
        When the file cannot be read or is not valid YAML.

    """
    try:
        with open(path, encoding='utf-8') as stream:
            text = stream.read()
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else err
        raise ParamFileError(f"params file '{path}' cannot be read: {_one_line(reason)}") from None
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as err:
        line, column, problem = _yaml_problem(err)
        where = f' (line {line}, column {column})' if line is not None else ''
        raise ParamFileError(
            f"params file '{path}' is not valid YAML{where}: {problem}; " + EXPECTED) from None


def read_blocks(path):
    """
    Return every ``(node_name, parameters)`` block of a parameters file, in file order.

    ``node_name`` is the key as written (with namespaces of nested mappings
    joined by ``/``); ``parameters`` maps dotted names to values.

    Raises
    ------
    ParamFileError
        When the file cannot be read, is not valid YAML or has no
        ``ros__parameters`` block.

    """
    data = read_yaml(path)
    blocks = _walk(data, '', [], path) if isinstance(data, dict) else []
    if not blocks:
        raise ParamFileError(f"params file '{path}' has no ros__parameters block; " + EXPECTED)
    return blocks


def _key_regex(key):
    """Return a regex matching the fully qualified node names that ``key`` selects."""
    tokens = [t for t in key.strip('/').split('/') if t]
    parts = []
    for token in tokens:
        if token == '**':
            parts.append('(?:/[^/]+)*')
        else:
            parts.append('/' + '[^/]*'.join(re.escape(p) for p in token.split('*')))
    return re.compile('^' + ''.join(parts) + '$')


def rank(key):
    """
    Return the order in which a node-name key's block applies (rcl's order).

    0 for a key selecting every node (``/**``), 1 for another wildcard, 2 for
    a name: a later block overrides an earlier one.
    """
    if key.strip('/') == '**':
        return 0
    return 1 if '*' in key else 2


def matches(key, node_name):
    """
    Return whether the node-name key ``key`` of a parameters file selects ``node_name``.

    A fully qualified ``node_name`` (``/ns/node``) is matched against the
    whole key, a relative key being in the root namespace.  A bare name
    (``node``) has no known namespace, so only the key's last token counts
    (``/**`` and ``/ns/node`` both select ``node``).
    """
    key = str(key)
    if rank(key) == 0:
        return True
    if node_name.startswith('/'):
        return bool(_key_regex(key).match('/' + node_name.strip('/')))
    last = key.strip('/').split('/')[-1]
    if last == '**':
        return True
    return bool(_key_regex(last).match('/' + node_name))


def select(blocks, node_name):
    """
    Return the parameters that apply to ``node_name`` from ``read_blocks`` output.

    Every block whose key matches is used: ``/**`` first, then other
    wildcard keys, then exact names, later blocks overriding earlier ones of
    the same kind.  When no block names the node (``/**`` aside), the first
    other block of the file is used, over the ``/**`` ones.

    Parameters
    ----------
    blocks : list of (str, dict)
        As returned by :func:`read_blocks`.
    node_name : str or sequence of str
        The node's name, or several names any of which may match.

    """
    names = [node_name] if isinstance(node_name, str) else list(node_name)
    chosen = [(key, params) for key, params in blocks
              if any(matches(key, name) for name in names)]
    if all(rank(key) == 0 for key, _ in chosen):
        rest = [block for block in blocks if block not in chosen]
        chosen += rest[:1]
    merged = {}
    for _, params in sorted(chosen, key=lambda block: rank(block[0])):
        merged.update(params)
    return merged


def load_parameters(path, node_name):
    """
    Return the parameters a parameters file gives the node ``node_name``.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.
    node_name : str or sequence of str
        The node's (bare or fully qualified) name, or several candidates.

    Returns
    -------
    dict
        Parameter values by (dotted) name: the matching block merged over
        ``/**``, else the first block (see :func:`select`).

    Raises
    ------
    ParamFileError
        When the file cannot be read, is not valid YAML or has no
        ``ros__parameters`` block.

    """
    return select(read_blocks(path), node_name)


def parse_value(text):
    """
    Return a parameter value written as YAML, as in a parameters file.

    Raises
    ------
    ValueError
        For text that is not YAML, is empty or null, or is a mapping.

    """
    try:
        value = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as err:
        raise ValueError(f'not valid YAML: {_yaml_problem(err)[2]}') from None
    if value is None:
        raise ValueError('a value is needed (a number, true/false, a string or a [list])')
    if isinstance(value, dict):
        raise ValueError('a mapping is not a parameter value; set NAME.KEY=VALUE instead')
    return value


def parse_set(text):
    """
    Return ``(name, value)`` from a ``NAME=VALUE`` override, VALUE read as YAML.

    Examples: ``area=2.0``, ``a=[-2.0]``, ``state_names=[c1, c2]``,
    ``outflow_model=sqrt``, ``allow_unstable=true``.

    Raises
    ------
    ValueError
        When the text is not ``NAME=VALUE`` or VALUE is not a parameter value.

    """
    name, sep, raw = str(text).partition('=')
    name = name.strip()
    form = "expected NAME=VALUE, e.g. --set area=2.0 or --set 'a=[-2.0]'"
    if not sep or not _NAME.match(name):
        raise ValueError(f'--set {text!r}: {form}')
    try:
        value = parse_value(raw)
    except ValueError as err:
        raise ValueError(f'--set {text!r}: {err}') from None
    return name, value
