"""
Parameter specifications and validation, shared by the core, the CLI and the nodes.

A :class:`Param` describes one named parameter: its kind, default, unit,
allowed range or choices and a description.  The ROS nodes turn the same
specifications into parameter descriptors, so a value is judged by one rule
everywhere.  Every rejection is a :class:`ParameterError` whose message names
the parameter, the value and what is allowed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import math
import numbers
from typing import Any, cast, SupportsInt, TypeVar

KINDS = ('float', 'int', 'bool', 'str', 'float_list', 'str_list')

#: "No limit" for a bound that is a parameter (ROS doubles must be finite).
NO_LIMIT = 1.0e300

_Entry = TypeVar('_Entry')


class ParameterError(ValueError):
    """A parameter value that is not allowed; the message says why."""

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"parameter '{name}' = {value!r} is not allowed: {allowed}")


@dataclass(frozen=True)
class Param:
    """
    Specification of one parameter.

    Parameters
    ----------
    name : str
        Parameter name (a ROS parameter name too).
    default : object
        Default value, of the parameter's kind.
    description : str
        One line for users; the unit is appended by :meth:`describe`.
    kind : str
        One of ``KINDS``.
    unit : str
        SI unit, empty for dimensionless values.
    minimum, maximum : float or None
        Bounds for numbers (and for every element of a number list).
    min_exclusive, max_exclusive : bool
        Whether the bounds themselves are excluded.
    choices : tuple of str or None
        Allowed values for a ``str`` parameter.
    length : int or None
        Required length of a list parameter.
    read_only : bool
        Whether a node refuses changes at run time.

    """

    name: str
    default: object
    description: str
    kind: str = 'float'
    unit: str = ''
    minimum: float | None = None
    maximum: float | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = False

    def allowed(self) -> str:
        """Return the allowed values as text, e.g. ``a number > 0 [m^2]``."""
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        what = {
            'float': 'a finite number', 'int': 'an integer', 'bool': 'true or false',
            'str': 'a string', 'float_list': 'a list of finite numbers',
            'str_list': 'a list of strings',
        }[self.kind]
        if self.length is not None:
            what += f' of length {self.length}'
        bounds = []
        if self.minimum is not None:
            bounds.append(('> ' if self.min_exclusive else '>= ') + f'{self.minimum:g}')
        if self.maximum is not None:
            bounds.append(('< ' if self.max_exclusive else '<= ') + f'{self.maximum:g}')
        if bounds:
            what += (' (each ' if self.kind.endswith('list') else ' ') + ' and '.join(bounds)
            what += ')' if self.kind.endswith('list') else ''
        if self.unit:
            what += f' [{self.unit}]'
        return what

    def describe(self) -> str:
        """Return the description with the unit, for a ROS parameter descriptor."""
        return f'{self.description} [{self.unit}]' if self.unit else self.description

    def validate(self, value: Any) -> Any:
        """
        Return ``value`` coerced to this parameter's kind, or raise.

        The result's type follows ``kind`` (``float``, ``int``, ``bool``, ``str``
        or a tuple of floats or strings), which is why it is typed ``Any``.

        Raises
        ------
        ParameterError
            If the value has the wrong type, is not finite, is out of range,
            is not among the choices or has the wrong length.

        """
        if self.kind in ('float', 'int'):
            return self._check_number(value, value)
        if self.kind == 'bool':
            if isinstance(value, bool):
                return value
            raise ParameterError(self.name, value, self.allowed())
        if self.kind == 'str':
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ParameterError(self.name, value, self.allowed())
            return value
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            raise ParameterError(self.name, value, self.allowed())
        items = list(value)
        if self.length is not None and len(items) != self.length:
            raise ParameterError(self.name, value, self.allowed())
        if self.kind == 'str_list':
            if not all(isinstance(s, str) and s for s in items):
                raise ParameterError(self.name, value, self.allowed())
            return tuple(items)
        return tuple(self._check_number(v, value) for v in items)

    def _check_number(self, item: object, whole: object) -> int | float:
        """Check one number (``whole`` is the value reported on failure)."""
        integral = self.kind == 'int'
        if isinstance(item, bool) or not isinstance(item, numbers.Real):
            raise ParameterError(self.name, whole, self.allowed())
        if integral:
            if isinstance(item, float) and not item.is_integer():
                raise ParameterError(self.name, whole, self.allowed())
            # A Real (int, float, a numpy scalar) converts; numbers.Real's stub does not say so.
            number: int | float = int(cast(SupportsInt, item))
        else:
            number = float(item)
            if not math.isfinite(number):
                raise ParameterError(self.name, whole, self.allowed())
        low, high = self.minimum, self.maximum
        if low is not None and (number < low or (self.min_exclusive and number == low)):
            raise ParameterError(self.name, whole, self.allowed())
        if high is not None and (number > high or (self.max_exclusive and number == high)):
            raise ParameterError(self.name, whole, self.allowed())
        return number


def validate_all(specs: Sequence[Param], values: Mapping[str, Any]) -> dict[str, Any]:
    """
    Validate a mapping of values against a sequence of specifications.

    Parameters
    ----------
    specs : sequence of Param
        The known parameters.
    values : mapping
        Given values; missing ones take their defaults.

    Returns
    -------
    dict
        Every parameter's validated value, by name.

    Raises
    ------
    ParameterError
        For an unknown name (listing the known ones) or a bad value.

    """
    known = {p.name: p for p in specs}
    for name in values:
        if name not in known:
            raise ParameterError(
                name, values[name], 'unknown parameter; known: ' + ', '.join(sorted(known)))
    return {p.name: p.validate(values[p.name]) if p.name in values else p.default
            for p in specs}


def lookup(registry: Mapping[str, _Entry], name: str, what: str,
           plural: str | None = None) -> _Entry:
    """
    Return ``registry[name]``: a registry's entry (a class) by its name.

    Raises
    ------
    ValueError
        For an unknown name: ``unknown <what> 'name'; valid <plural>: ...``
        listing the registry's names (``plural`` defaults to ``what + 's'``).

    """
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise ValueError(f'unknown {what} {name!r}; valid {plural or what + "s"}: '
                         + ', '.join(registry)) from None


def as_list(value: object) -> object:
    """
    Return a tuple ``value`` as a list, any other value as it is.

    :class:`Param` keeps a list value as a tuple; rclpy, YAML without Python
    tags and launch_ros want lists.
    """
    return list(value) if isinstance(value, tuple) else value


def as_lists(values: Mapping[str, object]) -> dict[str, object]:
    """Return ``{name: as_list(value)}`` of a dict of parameter values."""
    return {name: as_list(value) for name, value in values.items()}
