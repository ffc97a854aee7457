"""
A parameters file read as rcl reads it: scalar types, tags, keys, and one-line errors.

The typing rules are those of ``dynsim_ros.params.paramfile``'s module
docstring: rcl's bool spellings, then C's ``strtol`` (base 0, 64 bits), then
``strtod`` (a range error makes a string), else a string; quoted is a string.
"""

import math

from dynsim_ros.params.paramfile import (
    EXPECTED, load_parameters, matches, ParamFileError, parse_set, parse_value, rank,
    rcl_scalar, read_blocks, read_yaml, select)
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
    ('0x0p-5', 0.0),                                 # zero is not an underflow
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
    """The infinities: strtod's ``inf``/``infinity`` and YAML's ``.inf`` spellings, signed."""
    assert rcl_scalar(text) == value


@pytest.mark.parametrize('text', ['nan', 'NaN', '-nan', 'nan(12)', '.nan', '.NaN', '.NAN'])
def test_nans(text):
    """The NaNs: strtod's ``nan`` (with an optional ``(chars)``) and YAML's ``.nan`` spellings."""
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


def test_anchors_and_aliases(tmp_path):
    """An alias is the anchored value (rcl's YAML parser resolves them too)."""
    path = tmp_path / 'p.yaml'
    path.write_text('n:\n  ros__parameters:\n    a: &x 1.5\n    b: *x\n')
    assert load_parameters(str(path), 'n') == {'a': 1.5, 'b': 1.5}


def test_a_list_as_a_key_is_refused(tmp_path):
    """A key must be a name: a list key is refused (YAML's unhashable key), with its line."""
    path = tmp_path / 'p.yaml'
    path.write_text('n:\n  ros__parameters:\n    ? [a, b]\n    : 1\n')
    with pytest.raises(ParamFileError, match=r'\(line 3, column 7\): found unhashable key;'):
        read_blocks(str(path))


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
    with pytest.raises(ValueError, match=r'^not valid YAML: expected the node content, but '
                       r"found '<stream end>'$"):
        parse_value('[1,')


@pytest.mark.parametrize('text', ['area', '=2', 'bad name=1'])
def test_parse_set_says_the_form(text):
    """Not ``NAME=VALUE``: the text quoted, then the form with two examples."""
    with pytest.raises(ValueError) as err:
        parse_set(text)
    message = str(err.value)
    assert message.startswith(f'--set {text!r}: expected NAME=VALUE, ')
    assert message.endswith("e.g. --set area=2.0 or --set 'a=[-2.0]'")


# --- one-line errors naming the file, the line and what is expected --------------------


def write(tmp_path, content, name='p.yaml'):
    """Write ``content`` (str or bytes) to a file under ``tmp_path``; return its path."""
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return str(path)


def file_error(path):
    """Return the one-line message of the ParamFileError ``read_blocks(path)`` raises."""
    with pytest.raises(ParamFileError) as err:
        read_blocks(path)
    text = str(err.value)
    assert '\n' not in text and f"params file '{path}'" in text
    return text


def test_yaml_error_gives_line_column_and_problem(tmp_path):
    """The 1-based line and column YAML stops at, its problem, then what is expected."""
    # The unclosed flow list of line 3 is found unclosed at the end: line 4, column 1.
    text = file_error(write(tmp_path, 'node:\n  ros__parameters:\n    a: [1, 2\n'))
    assert "is not valid YAML (line 4, column 1): expected ',' or ']'" in text
    assert text.endswith('; ' + EXPECTED)
    # An alias to nothing: line 1, column 4 (the '*').
    text = file_error(write(tmp_path, 'a: *x\n'))
    assert "(line 1, column 4): found undefined alias 'x'; " in text


def test_yaml_error_problem_before_its_context(tmp_path):
    """The problem (``found unexpected end of stream``), not the context, is reported."""
    text = file_error(write(tmp_path, "a: 'x\n"))
    assert '(line 2, column 1): found unexpected end of stream;' in text
    assert 'while scanning' not in text


def test_yaml_error_without_a_position_has_no_line(tmp_path):
    """A reader error (a control character) has no mark: no line, its text on one line."""
    text = file_error(write(tmp_path, 'a: \x07\n'))
    assert 'is not valid YAML: unacceptable character #x0007' in text
    assert '(line' not in text and 'position 3;' in text


@pytest.mark.parametrize('content, reason', [
    (b'\xff\xfe', "'utf-8' codec can't decode byte 0xff in position 0"),
    (None, 'Is a directory'),
])
def test_unreadable_file_gives_the_reason(tmp_path, content, reason):
    """Not UTF-8, or not a file: ``cannot be read: REASON`` (strerror for an OSError)."""
    path = str(tmp_path) if content is None else write(tmp_path, content)
    text = file_error(path)
    assert f"params file '{path}' cannot be read: {reason}" in text


def test_missing_file_reason_is_strerror(tmp_path):
    """A missing file: the OS's reason alone, not the exception's repr."""
    path = str(tmp_path / 'missing.yaml')
    assert file_error(path) == f"params file '{path}' cannot be read: No such file or directory"


def test_ros_parameters_at_the_top_is_refused(tmp_path):
    """``ros__parameters`` without a node name above it."""
    path = write(tmp_path, 'ros__parameters:\n  a: 1\n')
    assert file_error(path) == (f"params file '{path}': 'ros__parameters' must be under a "
                                'node name; ' + EXPECTED)


def test_ros_parameters_not_a_mapping_shows_what_it_got(tmp_path):
    """``ros__parameters: 5``: the node named, the value shown, what is expected."""
    path = write(tmp_path, 'ns:\n  node:\n    ros__parameters: 5\n')
    assert file_error(path) == (f"params file '{path}': the ros__parameters of 'ns/node' are "
                                'not a mapping of NAME: VALUE (got 5); ' + EXPECTED)


def test_no_block_message(tmp_path):
    """A file with no ``ros__parameters`` block anywhere."""
    path = write(tmp_path, 'node:\n  other: {a: 1}\n')
    assert file_error(path) == f"params file '{path}' has no ros__parameters block; " + EXPECTED


def test_read_yaml_types_the_document(tmp_path):
    """``read_yaml`` returns the whole document, typed as rcl types it."""
    path = write(tmp_path, "a: 010\nb: [on, '1']\n")
    assert read_yaml(path) == {'a': 8, 'b': [True, '1']}


# --- blocks: namespaces and nesting ------------------------------------------------------


def test_namespace_keys_are_joined_with_one_slash(tmp_path):
    """``/sim/: {/tank: ...}`` is ``/sim/tank``; a block may hold nested node blocks."""
    path = write(tmp_path, 'skip: 5\n'
                           '/sim/:\n  /tank:\n    ros__parameters: {a: 1}\n'
                           'outer:\n  ros__parameters: {b: 2}\n  inner:\n'
                           '    ros__parameters: {c: 3}\n')
    assert read_blocks(path) == [('/sim/tank', {'a': 1}), ('outer', {'b': 2}),
                                 ('outer/inner', {'c': 3})]


def test_only_slashes_are_trimmed_where_names_join(tmp_path):
    """``nsX: {Xnode: ...}`` is ``nsX/Xnode``: letters at the joint stay."""
    path = write(tmp_path, 'nsX:\n  Xnode:\n    ros__parameters: {a: 1}\n')
    assert read_blocks(path) == [('nsX/Xnode', {'a': 1})]


def test_nested_parameters_are_dotted_at_every_depth(tmp_path):
    """``a: {b: {c: 1}, d: 2}`` is ``a.b.c = 1`` and ``a.d = 2``."""
    path = write(tmp_path, 'n:\n  ros__parameters:\n    a: {b: {c: 1}, d: 2}\n    e: 3\n')
    assert read_blocks(path) == [('n', {'a.b.c': 1, 'a.d': 2, 'e': 3})]


# --- which blocks apply ------------------------------------------------------------------


@pytest.mark.parametrize('key, order', [
    ('/**', 0), ('**', 0), ('/**/', 0),
    ('/**/tank', 1), ('/ns/*', 1), ('t*', 1),
    ('/ns/tank', 2), ('tank', 2), ('X/**', 1),
])
def test_rank(key, order):
    """``/**`` (however slashed) first, other wildcards next, names last."""
    assert rank(key) == order


@pytest.mark.parametrize('key, name, selected', [
    ('/**', 'anything', True),
    ('**', '/a/b', True),
    ('tank', '/tank', True),                 # a relative key is in the root namespace
    ('tank', '/ns/tank', False),
    ('/ns/tank', '/ns/tank/', True),         # the node name's slashes are trimmed
    ('/ns/tankX', '/ns/tankX', True), ('X', '/X', True), ('/ns/X', 'X', True),
    ('/ns/tank/', 'tank', True),             # the key's slashes are trimmed too
    ('/a*b', '/ab', True), ('/a*b', '/axyb', True), ('/a*b', '/a/b', False),
    ('/a.b', '/axb', False),                 # a key's characters are literal
    ('/ns/**', '/ns', True),                 # ** is zero or more tokens
    ('/ns/**', '/ns/a/b', True), ('/ns/**', '/other/a', False),
    ('/**/x', '/x', True), ('/**/x', '/a/b/x', True), ('/**/x', '/a/b/y', False),
    ('/ns/tank', '/ns/tank2', False), ('/ns/tank', '/x/ns/tank', False),
    # A bare name: only the key's last token counts.
    ('/ns/tank', 'tank', True), ('/ns/*', 'pump', True), ('/ns/**', 'pump', True),
    ('/ns/t*', 'pump', False), ('/a/b', 'c', False), ('/a/b', 'b', True),
])
def test_matches(key, name, selected):
    """The node-name keys of rcl against fully qualified and bare node names."""
    assert matches(key, name) is selected


def test_select_orders_by_kind_not_by_file_position():
    """Names override wildcards, which override ``/**``, wherever they are in the file."""
    blocks = [('/ns/a', {'x': 1}), ('/**/a*', {'x': 2, 'y': 2}),
              ('/**', {'x': 3, 'y': 3, 'z': 3})]
    assert select(blocks, '/ns/a') == {'x': 1, 'y': 2, 'z': 3}


def test_select_orders_by_rank_not_by_key_text():
    """``/a`` sorts before ``/a*`` as text, but the exact name overrides the wildcard."""
    assert select([('/a', {'x': 1}), ('/a*', {'x': 2})], '/a') == {'x': 1}


def test_select_later_block_of_the_same_kind_wins():
    """Two blocks of one rank: the later in the file overrides."""
    blocks = [('/a', {'x': 1}), ('/a', {'x': 2})]
    assert select(blocks, '/a') == {'x': 2}


def test_select_falls_back_to_the_first_other_block_only_without_a_match():
    """Only ``/**`` matches: the first non-``/**`` block joins it, over it."""
    blocks = [('/**', {'x': 0, 'w': 0}), ('/b', {'x': 1}), ('/c', {'x': 2})]
    assert select(blocks, '/nobody') == {'x': 1, 'w': 0}
    # A wildcard that matches is a match: no fallback to /b.
    blocks = [('/**', {'x': 0}), ('/b', {'x': 1}), ('/n*', {'y': 5})]
    assert select(blocks, '/nobody') == {'x': 0, 'y': 5}
    # No block at all matches and there is no /**: the first block.
    assert select([('/b', {'x': 1}), ('/c', {'x': 2})], '/z') == {'x': 1}


def test_select_any_of_several_names():
    """A sequence of names selects each block matching one of them."""
    blocks = [('/p', {'a': 1}), ('/q', {'b': 2}), ('/r', {'c': 3})]
    assert select(blocks, ('/p', '/q')) == {'a': 1, 'b': 2}
