"""
A parameters file read as rcl reads it: scalar types, tags, keys, and one-line errors.

The typing rules are those of ``dynsim_ros.params.paramfile``'s module
docstring: rcl's bool spellings, then C's ``strtol`` (base 0, 64 bits), then
``strtod`` (a range error makes a string), else a string; quoted is a string.
"""

import math

from dynsim_ros.params.paramfile import (
    EXPECTED, load_parameters, matches, ParamFileError, parse_value, rank, rcl_scalar,
    read_blocks, read_yaml, select)
import pytest

BOOLS = [(text, True) for text in 'Y y yes Yes YES true True TRUE on On ON'.split()] + [
    (text, False) for text in 'N n no No NO false False FALSE off Off OFF'.split()]


@pytest.mark.parametrize('text, value', BOOLS)
def test_bool_spellings(text, value):
    """Every documented spelling of true and false, in lower, Capitalised and UPPER case."""
    assert rcl_scalar(text) is value


@pytest.mark.parametrize('text', ['tRUE', 'yES', 'oN', 'nO', 'truee', 'Off.'])
def test_other_case_mixes_are_strings(text):
    """Only the three cases are bools; any other mix stays the text."""
    assert rcl_scalar(text) == text


@pytest.mark.parametrize('text, value', [
    ('0', 0), ('-5', -5), ('+5', 5), ('42', 42),
    ('0x1F', 31), ('0X1f', 31), ('-0x10', -16),      # hex: 1*16 + 15; -(1*16)
    ('010', 8), ('00', 0), ('-017', -15),            # octal: 1*8 + 0; -(1*8 + 7)
    (' 7', 7),                                       # strtol skips leading white space
    ('9223372036854775807', 2 ** 63 - 1),            # the largest int64
    ('-9223372036854775808', -2 ** 63),              # the smallest int64
])
def test_integers_as_strtol_base_0_reads_them(text, value):
    """Decimal, ``0x`` hex and ``0`` octal, whole, within 64 bits: an int."""
    result = rcl_scalar(text)
    assert result == value and type(result) is int


@pytest.mark.parametrize('text, value', [
    ('9223372036854775808', 2.0 ** 63),              # int64 overflow: strtod reads it
    ('-9223372036854775809', -2.0 ** 63),            # rounds to -2^63 as a double
    ('08', 8.0),                                     # not octal: strtod's decimal 8
    ('1e-3', 0.001), ('1.', 1.0), ('.5', 0.5), ('-.5e1', -5.0), ('1e+2', 100.0),
    ('0e-400', 0.0),                                 # zero is not an underflow
    ('0x1p3', 8.0), ('0X1P-1', 0.5),                 # hex floats: 1*2^3, 1*2^-1
    ('0x1.8p1', 3.0), ('0x1.8', 1.5), ('0x.8', 0.5),  # 1.5*2, 1 + 8/16, 8/16
    ('-0x1p-1', -0.5),
])
def test_floats_as_strtod_reads_them(text, value):
    """What strtol does not read whole in 64 bits but strtod does: a float."""
    result = rcl_scalar(text)
    assert result == value and type(result) is float


@pytest.mark.parametrize('text, value', [
    ('inf', math.inf), ('-INF', -math.inf), ('+Inf', math.inf), ('infinity', math.inf),
    ('-Infinity', -math.inf),
    ('.inf', math.inf), ('-.Inf', -math.inf), ('+.INF', math.inf),  # YAML's spellings
])
def test_infinities(text, value):
    """strtod's ``inf``/``infinity`` and YAML's ``.inf`` spellings, signed."""
    assert rcl_scalar(text) == value


@pytest.mark.parametrize('text', ['nan', 'NaN', '-nan', 'nan(12)', '.nan', '.NaN', '.NAN'])
def test_nans(text):
    """strtod's ``nan`` (with an optional ``(chars)``) and YAML's ``.nan`` spellings."""
    assert math.isnan(rcl_scalar(text))


@pytest.mark.parametrize('text', [
    'null', '~', '1_000', '2001-12-14', '1:30', 'x0x', '0x', '1e', '0x.p1', '5 ', '1.2.3',
    '1e400', '-1e400',                 # overflow: strtod's ERANGE
    '1e-400',                          # underflow to zero: ERANGE
    '0x1p2000', '-0x1p2000',           # hex overflow (float.fromhex would raise)
    '0x1p-2000', '0xep-2000',          # hex underflow; 'e' is a hex digit, not an exponent
    '.Nan', '.iNf', 'infx', 'nan(1-2)',
])
def test_everything_else_is_the_text(text):
    """What neither strtol nor strtod reads whole (or only with a range error) is a string."""
    assert rcl_scalar(text) == text


def test_quoted_and_str_tagged_scalars_are_strings(tmp_path):
    """A quoted scalar or ``!!str`` is the string itself; an empty unquoted value is None."""
    assert parse_value("['1.0', \"true\", !!str 5, 5, true, '']") == [
        '1.0', 'true', '5', 5, True, '']
    path = tmp_path / 'p.yaml'
    path.write_text("node:\n  ros__parameters:\n    a:\n    b: ''\n")
    assert load_parameters(str(path), 'node') == {'a': None, 'b': ''}


def test_tags_are_ignored_but_str():
    """``!!float 1`` is still the int 1, ``!!int 1.5`` the float; a tuple tag a plain list."""
    assert parse_value('!!float 1') == 1 and type(parse_value('!!float 1')) is int
    assert parse_value('!!int 1.5') == 1.5
    value = parse_value('!!python/tuple [1, 2]')
    assert value == [1, 2] and type(value) is list
    assert parse_value('!!set [a]') == ['a']


def test_mapping_keys_are_strings(tmp_path):
    """An unquoted key is a name as written, not typed: ``1``, ``true`` and ``1.5``."""
    path = tmp_path / 'p.yaml'
    path.write_text('node:\n  ros__parameters:\n    1: a\n    true: b\n    g:\n      1.5: c\n')
    assert load_parameters(str(path), 'node') == {'1': 'a', 'true': 'b', 'g.1.5': 'c'}


def test_parse_value_messages():
    """Empty, null-like or mapping text is refused, saying what is wanted instead."""
    with pytest.raises(ValueError, match=r'^a value is needed \(a number, true/false, a '
                       r'string or a \[list\]\)$'):
        parse_value('')
    with pytest.raises(ValueError, match=r'^a mapping is not a parameter value; set '
                       r'NAME\.KEY=VALUE instead$'):
        parse_value('{b: 1}')
    with pytest.raises(ValueError, match=r'^not valid YAML: '):
        parse_value('[1,')
