"""ROS 2 parameter files read without ROS: block selection, errors and --set values."""

from dynsim_ros.params.paramfile import load_parameters, matches, ParamFileError, parse_set
from dynsim_ros.params.paramfile import read_blocks
import pytest

FILE = """\
/**:
  ros__parameters:
    use_sim_time: false
    area: 1.0
    integrator: euler
/sim/tank_plant:
  ros__parameters:
    area: 2.0
    small: 1e-3
    big: 1.0e3
    names: [c1, c2]
    controller:
      gains:
        kp: 0.5
two_tank_plant:
  ros__parameters:
    area1: 3.0
sim:
  table_plant:
    ros__parameters:
      mass: 18.0
/**/lti*:
  ros__parameters:
    a: [-2.0]
"""


@pytest.fixture
def params_file(tmp_path):
    """Write the example parameters file and return its path."""
    path = tmp_path / 'params.yaml'
    path.write_text(FILE)
    return str(path)


def write(tmp_path, text, name='p.yaml'):
    """Write ``text`` to a file under ``tmp_path`` and return its path."""
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_blocks_in_file_order_with_dotted_names(params_file):
    """Every block is read, nested namespaces joined and nested parameters dotted."""
    blocks = read_blocks(params_file)
    assert [key for key, _ in blocks] == [
        '/**', '/sim/tank_plant', 'two_tank_plant', 'sim/table_plant', '/**/lti*']
    tank = dict(blocks)['/sim/tank_plant']
    assert tank['controller.gains.kp'] == 0.5
    assert tank['names'] == ['c1', 'c2']


def test_numbers_in_exponent_form_are_numbers(params_file):
    """``1e-3`` and ``1.0e3`` are floats, as ROS reads them (PyYAML alone would not)."""
    tank = dict(read_blocks(params_file))['/sim/tank_plant']
    assert tank['small'] == 0.001 and isinstance(tank['small'], float)
    assert tank['big'] == 1000.0 and isinstance(tank['big'], float)


@pytest.mark.parametrize('name', ['tank_plant', '/sim/tank_plant'])
def test_specific_block_is_merged_over_the_wildcard(params_file, name):
    """The matching block overrides ``/**``, whose other values still apply."""
    values = load_parameters(params_file, name)
    assert values['area'] == 2.0
    assert values['use_sim_time'] is False
    assert values['integrator'] == 'euler'
    assert 'area1' not in values


def test_relative_key_is_in_the_root_namespace(params_file):
    """``two_tank_plant`` selects /two_tank_plant but not /sim/two_tank_plant."""
    assert load_parameters(params_file, '/two_tank_plant')['area1'] == 3.0
    assert load_parameters(params_file, 'two_tank_plant')['area1'] == 3.0
    assert 'area1' not in load_parameters(params_file, '/sim/two_tank_plant')


def test_nested_namespace_mapping(params_file):
    """``sim: {table_plant: ...}`` is the node /sim/table_plant."""
    assert load_parameters(params_file, '/sim/table_plant')['mass'] == 18.0
    assert load_parameters(params_file, 'table_plant')['mass'] == 18.0


def test_wildcards():
    """``*`` matches within one token, ``**`` across any number of tokens."""
    assert matches('/**', '/any/node')
    assert matches('/**/lti*', '/a/b/lti_plant')
    assert matches('/**/lti*', '/lti')
    assert not matches('/**/lti*', '/a/tank')
    assert matches('/ns/*', '/ns/node')
    assert not matches('/ns/*', '/ns/deeper/node')
    assert not matches('/ns/node', '/other/node')


def test_any_of_several_names(params_file):
    """A sequence of names selects the blocks matching any of them."""
    assert load_parameters(params_file, ['lti', 'lti_plant'])['a'] == [-2.0]


def test_first_block_when_no_name_matches(params_file):
    """No block for the node: the first block other than ``/**``, over ``/**``."""
    values = load_parameters(params_file, 'nobody')
    assert values['area'] == 2.0 and values['use_sim_time'] is False


def test_only_wildcard_block(tmp_path):
    """A file with only ``/**`` gives its parameters to every node."""
    path = write(tmp_path, '/**:\n  ros__parameters:\n    step_size: 0.02\n')
    assert load_parameters(path, 'tank_plant') == {'step_size': 0.02}


def test_empty_parameters_block(tmp_path):
    """An empty ros__parameters block is allowed and gives nothing."""
    assert load_parameters(write(tmp_path, 'node:\n  ros__parameters:\n'), 'node') == {}


def one_line_error(path, node='node'):
    """Return the message of the ParamFileError loading ``path`` raises."""
    with pytest.raises(ParamFileError) as err:
        load_parameters(path, node)
    text = str(err.value)
    assert '\n' not in text
    return text


def test_malformed_yaml_names_file_and_line(tmp_path):
    """A YAML syntax error gives the path, the line and what is expected."""
    path = write(tmp_path, 'node:\n  ros__parameters:\n    a: [1, 2\n    b: 3\n')
    text = one_line_error(path)
    assert path in text and 'not valid YAML' in text and 'line ' in text
    assert 'ros__parameters' in text


def test_bad_indentation_line_number(tmp_path):
    """The reported line is the one YAML stops at (1-based)."""
    path = write(tmp_path, 'node:\n  ros__parameters:\n    a: 1\n   b: 2\n')
    assert '(line 4,' in one_line_error(path)


def test_missing_file(tmp_path):
    """A missing file is a ParamFileError naming it."""
    path = str(tmp_path / 'missing.yaml')
    text = one_line_error(path)
    assert path in text and 'cannot be read' in text


@pytest.mark.parametrize('text', ['', 'area: 2.0\n', '- a\n- b\n', 'node:\n  area: 1\n'])
def test_no_ros_parameters_block(tmp_path, text):
    """A file without any ros__parameters block says what is expected."""
    msg = one_line_error(write(tmp_path, text))
    assert 'no ros__parameters block' in msg and 'NODE_NAME' in msg


def test_parameters_not_a_mapping(tmp_path):
    """A ros__parameters that is not a mapping is refused with the node named."""
    msg = one_line_error(write(tmp_path, 'node:\n  ros__parameters: [1, 2]\n'))
    assert "'node'" in msg and 'mapping' in msg


@pytest.mark.parametrize('text, expected', [
    ('a=[-2.0]', ('a', [-2.0])),
    ('state_names=[c1, c2]', ('state_names', ['c1', 'c2'])),
    ('outflow_model=sqrt', ('outflow_model', 'sqrt')),
    ('area=2', ('area', 2)),
    ('area=2.5', ('area', 2.5)),
    ('rate=1e-3', ('rate', 0.001)),
    ('allow_unstable=true', ('allow_unstable', True)),
    ('label=a=b', ('label', 'a=b')),
    ('gains.kp=-.5', ('gains.kp', -0.5)),
    (' area = 3.0', ('area', 3.0)),
    # As rcl reads ``-p NAME:=VALUE``: ``~`` and ``null`` are strings, ``y`` a bool.
    ('label=~', ('label', '~')),
    ('label=null', ('label', 'null')),
    ('allow_unstable=y', ('allow_unstable', True)),
])
def test_parse_set(text, expected):
    """``NAME=VALUE`` gives the name and the value read as YAML."""
    assert parse_set(text) == expected


@pytest.mark.parametrize('text', ['area', '=2', 'bad name=1', '1x=2', 'a=', 'a=[1,',
                                  'a={b: 1}', "a=''x", 'a= '])
def test_parse_set_rejects(text):
    """A malformed override is a one-line ValueError quoting it."""
    with pytest.raises(ValueError) as err:
        parse_set(text)
    assert repr(text) in str(err.value) and '\n' not in str(err.value)
