"""
One rule per parameter: ``Param`` coerces a good value and refuses a bad one, saying why.

Every refusal is a ``ParameterError`` naming the parameter, the value and what
is allowed (kind, length, bounds with their inclusiveness, unit, choices).
"""

import math

from dynsim_ros.params.spec import (
    as_list, as_lists, lookup, NO_LIMIT, Param, ParameterError, validate_all)
import numpy as np
import pytest


def refusal(spec, value):
    """Return the ParameterError ``spec.validate(value)`` raises."""
    with pytest.raises(ParameterError) as err:
        spec.validate(value)
    return err.value


# --- the message -----------------------------------------------------------------------


def test_message_names_the_parameter_the_value_and_what_is_allowed():
    """``parameter 'NAME' = repr(VALUE) is not allowed: ALLOWED``, parts kept as attributes."""
    err = ParameterError('area', -1.5, 'a finite number > 0 [m^2]')
    assert str(err) == "parameter 'area' = -1.5 is not allowed: a finite number > 0 [m^2]"
    assert (err.name, err.value, err.allowed) == ('area', -1.5, 'a finite number > 0 [m^2]')
    assert isinstance(err, ValueError)


def test_refusal_reports_the_whole_value_and_the_spec_allowed_text():
    """A bad list element reports the whole list, and ``allowed()`` of the spec."""
    spec = Param('gains', (1.0,), 'd', kind='float_list', minimum=0.0)
    err = refusal(spec, [1.0, -2.0])
    assert err.name == 'gains'
    assert err.value == [1.0, -2.0]
    assert err.allowed == 'a list of finite numbers (each >= 0)'


# --- allowed(): what the message says is allowed -------------------------------------


@pytest.mark.parametrize('spec, text', [
    (Param('x', 0.0, 'd'), 'a finite number'),
    (Param('x', 0, 'd', kind='int'), 'an integer'),
    (Param('x', False, 'd', kind='bool'), 'true or false'),
    (Param('x', '', 'd', kind='str'), 'a string'),
    (Param('x', (), 'd', kind='float_list'), 'a list of finite numbers'),
    (Param('x', (), 'd', kind='str_list'), 'a list of strings'),
])
def test_allowed_names_the_kind(spec, text):
    """Without bounds, unit or length the text is the kind alone."""
    assert spec.allowed() == text


def test_allowed_lists_the_choices_quoted():
    """A ``str`` with choices: ``one of 'a', 'b'`` (nothing else)."""
    spec = Param('x', 'a', 'd', kind='str', choices=('a', 'b'))
    assert spec.allowed() == "one of 'a', 'b'"


@pytest.mark.parametrize('kwargs, text', [
    # Inclusive bounds are >= and <=, exclusive ones > and <, joined by 'and'.
    ({'minimum': 1.0, 'maximum': 10.0}, 'a finite number >= 1 and <= 10'),
    ({'minimum': 0.0, 'min_exclusive': True}, 'a finite number > 0'),
    ({'maximum': 5.0, 'max_exclusive': True}, 'a finite number < 5'),
    ({'maximum': 5.0}, 'a finite number <= 5'),
    # %g: 1e-4 is 0.0001, NO_LIMIT is 1e+300.
    ({'minimum': 1e-4, 'maximum': NO_LIMIT}, 'a finite number >= 0.0001 and <= 1e+300'),
    ({'minimum': 0.0, 'unit': 'm^2'}, 'a finite number >= 0 [m^2]'),
    ({'unit': 's'}, 'a finite number [s]'),
])
def test_allowed_states_the_bounds_and_the_unit(kwargs, text):
    """Bounds follow the kind, the unit comes last in brackets."""
    assert Param('x', 1.0, 'd', **kwargs).allowed() == text


def test_allowed_of_a_list_says_each_element_and_the_length():
    """A number list: ``of length N`` after the kind, bounds as ``(each ...)``."""
    spec = Param('x', (0.0, 0.0), 'd', kind='float_list', length=2, minimum=-1.0,
                 maximum=1.0, max_exclusive=True, unit='m')
    assert spec.allowed() == 'a list of finite numbers of length 2 (each >= -1 and < 1) [m]'


def test_describe_appends_the_unit():
    """``describe`` is the description, then `` [unit]`` when there is one."""
    assert Param('x', 1.0, 'tank area', unit='m^2').describe() == 'tank area [m^2]'
    assert Param('x', 1.0, 'gain').describe() == 'gain'


# --- validate(): numbers ---------------------------------------------------------------


def test_float_is_coerced_to_float():
    """An int, a float or a numpy scalar gives a Python float."""
    spec = Param('x', 0.0, 'd')
    for value in (2, 2.0, np.float32(2.0), np.int64(2)):
        result = spec.validate(value)
        assert result == 2.0 and type(result) is float


@pytest.mark.parametrize('value', [math.inf, -math.inf, math.nan])
def test_float_must_be_finite(value):
    """Infinities and nan are refused (ROS doubles of ours are finite)."""
    err = refusal(Param('x', 0.0, 'd'), value)
    assert err.allowed == 'a finite number'


@pytest.mark.parametrize('value', [True, False, '1.0', None, [1.0]])
def test_number_refuses_bools_strings_and_lists(value):
    """A bool is not a number here, though Python counts it as an int."""
    refusal(Param('x', 0.0, 'd'), value)
    refusal(Param('x', 0, 'd', kind='int'), value)


def test_int_takes_whole_floats_and_refuses_fractions():
    """``3.0`` is the integer 3 (type int); ``2.5`` is refused."""
    spec = Param('x', 0, 'd', kind='int')
    result = spec.validate(3.0)
    assert result == 3 and type(result) is int
    assert type(spec.validate(np.int64(4))) is int
    assert refusal(spec, 2.5).allowed == 'an integer'


def test_int_bounds():
    """An int at a bound is allowed, past it is not."""
    spec = Param('x', 1, 'd', kind='int', minimum=1, maximum=3)
    assert spec.validate(1) == 1 and spec.validate(3) == 3
    refusal(spec, 0)
    refusal(spec, 4)


def test_inclusive_bounds_take_the_bound_itself():
    """``minimum``/``maximum`` without ``*_exclusive``: the bound is allowed."""
    spec = Param('x', 0.5, 'd', minimum=0.0, maximum=1.0)
    assert spec.validate(0.0) == 0.0
    assert spec.validate(1.0) == 1.0
    assert spec.validate(0.5) == 0.5
    refusal(spec, -1e-9)
    refusal(spec, 1.0 + 1e-9)


def test_exclusive_bounds_refuse_the_bound_itself():
    """``min_exclusive``/``max_exclusive``: the bound is refused, just inside is not."""
    low = Param('x', 1.0, 'd', minimum=0.0, min_exclusive=True)
    assert refusal(low, 0.0).allowed == 'a finite number > 0'
    assert low.validate(1e-12) == 1e-12
    high = Param('x', 0.0, 'd', maximum=1.0, max_exclusive=True)
    assert refusal(high, 1.0).allowed == 'a finite number < 1'
    assert high.validate(1.0 - 1e-12) == 1.0 - 1e-12


def test_exclusive_minimum_does_not_exclude_the_maximum():
    """Each ``*_exclusive`` flag belongs to its own bound."""
    spec = Param('x', 0.5, 'd', minimum=0.0, maximum=1.0, min_exclusive=True)
    assert spec.validate(1.0) == 1.0
    spec = Param('x', 0.5, 'd', minimum=0.0, maximum=1.0, max_exclusive=True)
    assert spec.validate(0.0) == 0.0


# --- validate(): bool, str and lists ---------------------------------------------------


def test_bool_takes_only_bools():
    """``True``/``False`` pass as they are; 1, 0 and 'true' are refused."""
    spec = Param('x', False, 'd', kind='bool')
    assert spec.validate(True) is True and spec.validate(False) is False
    for value in (1, 0, 'true', None):
        err = refusal(spec, value)
        assert (err.name, err.value, err.allowed) == ('x', value, 'true or false')


def test_str_with_and_without_choices():
    """Any string without choices; with them only a choice; never a non-string."""
    free = Param('x', '', 'd', kind='str')
    assert free.validate('') == '' and free.validate('any') == 'any'
    assert refusal(free, 3).allowed == 'a string'
    spec = Param('x', 'a', 'd', kind='str', choices=('a', 'b'))
    assert spec.validate('b') == 'b'
    assert refusal(spec, 'c').value == 'c'
    refusal(spec, None)


def test_float_list_gives_a_tuple_of_floats():
    """A list, tuple or array of numbers gives a tuple of Python floats."""
    spec = Param('x', (), 'd', kind='float_list')
    result = spec.validate([1, 2.5])
    assert result == (1.0, 2.5) and type(result) is tuple
    assert all(type(v) is float for v in result)
    assert spec.validate(np.array([3.0])) == (3.0,)
    assert spec.validate([]) == ()


@pytest.mark.parametrize('value', ['12', b'12', 3.0, None, [1.0, 'a'], [1.0, math.nan],
                                   [True]])
def test_float_list_refusals(value):
    """Not a list (a string is not one), or an element that is not a finite number."""
    err = refusal(Param('x', (), 'd', kind='float_list'), value)
    assert err.value is value


def test_list_length():
    """``length`` refuses a list of any other length, naming the required one."""
    spec = Param('x', (0.0, 0.0), 'd', kind='float_list', length=2)
    assert spec.validate((1.0, 2.0)) == (1.0, 2.0)
    err = refusal(spec, [1.0])
    assert (err.name, err.value) == ('x', [1.0])
    assert err.allowed == 'a list of finite numbers of length 2'
    refusal(spec, [1.0, 2.0, 3.0])
    names = Param('x', ('a',), 'd', kind='str_list', length=1)
    assert names.validate(['b']) == ('b',)
    refusal(names, ['b', 'c'])


def test_str_list_gives_a_tuple_of_non_empty_strings():
    """Each element a non-empty string; the result a tuple."""
    spec = Param('x', (), 'd', kind='str_list')
    result = spec.validate(['a', 'b'])
    assert result == ('a', 'b') and type(result) is tuple
    for value in (['a', ''], ['a', 1], 'ab', 5):
        assert refusal(spec, value).allowed == 'a list of strings'


# --- validate_all, lookup, as_list -----------------------------------------------------


def test_validate_all_defaults_and_validated_values():
    """Given values are validated, missing ones take their defaults, in spec order."""
    specs = (Param('a', 1.0, 'd'), Param('n', 2, 'd', kind='int'))
    result = validate_all(specs, {'n': 5.0})
    assert result == {'a': 1.0, 'n': 5} and type(result['n']) is int
    assert list(result) == ['a', 'n']
    assert validate_all(specs, {}) == {'a': 1.0, 'n': 2}


def test_validate_all_refuses_an_unknown_name_listing_the_known_sorted():
    """An unknown name is a ParameterError naming it, its value and the known names."""
    specs = (Param('zeta', 1.0, 'd'), Param('alpha', 1.0, 'd'))
    with pytest.raises(ParameterError) as err:
        validate_all(specs, {'alpha': 2.0, 'beta': 3})
    assert (err.value.name, err.value.value) == ('beta', 3)
    assert err.value.allowed == 'unknown parameter; known: alpha, zeta'


def test_validate_all_refuses_a_bad_value():
    """A known name with a bad value is that parameter's refusal."""
    with pytest.raises(ParameterError) as err:
        validate_all((Param('a', 1.0, 'd', minimum=0.0),), {'a': -1.0})
    assert err.value.name == 'a' and err.value.allowed == 'a finite number >= 0'


def test_lookup_returns_the_entry_or_lists_the_valid_names():
    """``unknown <what> 'name'; valid <plural>: a, b`` (plural defaults to what + 's')."""
    registry = {'euler': 1, 'rk4': 2}
    assert lookup(registry, 'rk4', 'integrator') == 2
    with pytest.raises(ValueError) as err:
        lookup(registry, 'rk5', 'integrator')
    assert str(err.value) == "unknown integrator 'rk5'; valid integrators: euler, rk4"
    with pytest.raises(ValueError) as err:
        lookup(registry, 'x', 'input policy', 'input policies')
    assert str(err.value) == "unknown input policy 'x'; valid input policies: euler, rk4"


def test_lookup_of_an_unhashable_name_is_the_same_error():
    """A list as the name is not a TypeError but the unknown-name message."""
    with pytest.raises(ValueError) as err:
        lookup({'a': 1}, ['a'], 'model')
    assert str(err.value) == "unknown model ['a']; valid models: a"


def test_as_list_turns_tuples_into_lists_only():
    """A tuple becomes a list; a list, a string or a number stays as it is."""
    assert as_list((1.0, 2.0)) == [1.0, 2.0] and type(as_list((1.0,))) is list
    same = [1]
    assert as_list(same) is same
    assert as_list('ab') == 'ab' and as_list(3) == 3
    assert as_lists({'a': (1,), 'b': 'x'}) == {'a': [1], 'b': 'x'}
