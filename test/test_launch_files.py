"""
The launch files start what the ``loop`` runner starts, checked without launch_ros.

launch and launch_ros are not installed here, so each
``launch/<scenario>.launch.py`` is parsed with :mod:`ast`: it must declare
the launch arguments of :mod:`dynsim_ros.loop.launching` and build its nodes
from :func:`~dynsim_ros.loop.launching.launch_nodes` for its own scenario.
That function is ROS-free and is checked here for every argument against
the scenario (the nodes, names, namespace, remaps and parameters files the
runner uses) and the clock plan.
"""

import ast
import os
import pathlib

from conftest import share
from dynsim_ros.loop import clocked
from dynsim_ros.loop.launching import LAUNCH_ARGUMENTS, launch_nodes, SETPOINT_NODE
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES
import pytest

LAUNCH = pathlib.Path(__file__).resolve().parent.parent / 'launch'

#: Names each launch file imports, by module.
IMPORTS = {('launch', 'LaunchDescription'), ('launch.actions', 'DeclareLaunchArgument'),
           ('launch.actions', 'OpaqueFunction'), ('launch.substitutions', 'LaunchConfiguration'),
           ('launch_ros.actions', 'Node'), ('dynsim_ros.loop.launching', 'LAUNCH_ARGUMENTS'),
           ('dynsim_ros.loop.launching', 'launch_nodes')}

#: Keyword arguments of launch_ros.actions.Node that launch_nodes may give.
NODE_KEYWORDS = {'package', 'executable', 'name', 'namespace', 'parameters', 'remappings',
                 'output', 'arguments', 'ros_arguments', 'exec_name', 'respawn'}


def _parse(name):
    """Return the launch file's imports, SCENARIO constant and function names."""
    tree = ast.parse((LAUNCH / f'{name}.launch.py').read_text())
    imports = {(node.module, alias.name) for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) for alias in node.names}
    constants = {t.id: ast.literal_eval(node.value) for node in tree.body
                 if isinstance(node, ast.Assign) for t in node.targets}
    funcs = {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}
    return imports, constants, funcs


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_launch_file_declares_the_arguments_and_uses_the_recipe(name):
    """Each launch file: the arguments, launch_nodes of its own scenario, Node per entry."""
    imports, constants, funcs = _parse(name)
    assert IMPORTS <= imports
    assert constants == {'SCENARIO': name}
    assert set(funcs) == {'generate_launch_description', '_nodes'}
    text = ast.unparse(funcs['generate_launch_description'])
    assert 'DeclareLaunchArgument(arg, default_value=default, description=meaning)' in text
    assert 'for arg, default, meaning in LAUNCH_ARGUMENTS' in text
    assert 'OpaqueFunction(function=_nodes)' in text
    nodes = ast.unparse(funcs['_nodes'])
    assert 'LaunchConfiguration(arg).perform(context) for arg, _, _ in LAUNCH_ARGUMENTS' in nodes
    assert 'Node(**kwargs) for kwargs in launch_nodes(SCENARIO, **values)' in nodes


def test_arguments_are_the_ones_ros_users_expect():
    """use_sim_time, controller, clock, real_time_factor, params_file, with defaults."""
    assert [(a, d) for a, d, _ in LAUNCH_ARGUMENTS] == [
        ('use_sim_time', 'false'), ('controller', 'builtin'), ('clock', 'none'),
        ('real_time_factor', '1.0'), ('params_file', '')]


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_default_launch_is_what_the_runner_starts(name):
    """Executables, names, namespace, remaps and config are those the runner uses."""
    scenario = load_scenario(name)
    nodes = launch_nodes(name)
    expected = scenario.nodes()
    assert [n['executable'] for n in nodes] == [e.executable for e in expected]
    for node, launch in zip(nodes, expected):
        assert set(node) <= NODE_KEYWORDS
        assert node['package'] == 'dynsim_ros' and node['name'] == launch.name
        assert node['namespace'] == scenario.namespace
        assert node['remappings'] == list(launch.remaps)
        assert node['parameters'] == [os.path.join(share(), 'config', f'scenario_{name}.yaml')]
        assert os.path.isfile(node['parameters'][0])


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_launch_file_is_installed(name):
    """Each launch file is installed to share/dynsim_ros/launch."""
    assert os.path.isfile(share('launch', f'{name}.launch.py'))


def test_external_controller_leaves_ours_out_and_publishes_the_setpoint():
    """controller:=external: no controller node; a signal node gives the setpoint profile."""
    scenario = load_scenario('aircraft_pitch')
    nodes = launch_nodes('aircraft_pitch', controller='external')
    assert [n['name'] for n in nodes] == ['aircraft_pitch', 'sensor', SETPOINT_NODE]
    setpoint = nodes[-1]
    assert setpoint['executable'] == 'signal' and setpoint['namespace'] == '/aircraft_pitch'
    assert setpoint['remappings'] == [('signal', 'setpoint')]
    assert setpoint['parameters'] == [{'profile': 'step:0.0,0.2,5.0', 'sample_time': 0.02}]
    assert scenario.params['controller']['setpoint_profile'] == 'step:0.0,0.2,5.0'


def test_use_sim_time_and_params_file_reach_every_node(tmp_path):
    """use_sim_time:=true and params_file:=FILE apply to each node, after the scenario."""
    extra = tmp_path / 'retune.yaml'
    extra.write_text('/**/controller:\n  ros__parameters:\n    kp: 0.03\n')
    nodes = launch_nodes('tank', use_sim_time='true', params_file=str(extra))
    for node in nodes:
        assert node['parameters'][1:] == [str(extra), {'use_sim_time': True}]
    with pytest.raises(ValueError, match='missing.yaml'):
        launch_nodes('tank', params_file=str(tmp_path / 'missing.yaml'))


@pytest.mark.parametrize('argument, value, message', [
    ('use_sim_time', 'maybe', "use_sim_time:='maybe' is not allowed: true or false"),
    ('controller', 'mine', "controller:='mine' is not allowed: one of builtin, external"),
    ('clock', 'wall', "clock:='wall' is not allowed: one of none, paced, lockstep"),
    ('real_time_factor', '-2', "real_time_factor:='-2' is not allowed: a number > 0"),
])
def test_bad_arguments_are_one_clear_error(argument, value, message):
    """A value that is not allowed names the argument, the value and what is allowed."""
    with pytest.raises(ValueError) as err:
        launch_nodes('tank', **{argument: value})
    assert message in str(err.value)


@pytest.mark.parametrize('clock', ['paced', 'lockstep'])
@pytest.mark.parametrize('controller', ['builtin', 'external'])
def test_clocked_launch_starts_the_clock_with_the_runners_plan(clock, controller):
    """clock:=paced|lockstep: the clock node first, every node with the loop's clock plan."""
    scenario = load_scenario('table')
    plan = clocked.plan(scenario, clock=clock, real_time_factor=2.5, controller=controller)
    nodes = launch_nodes('table', clock=clock, real_time_factor='2.5', controller=controller)
    first = nodes[0]
    assert (first['executable'], first['name'], first['namespace']) == ('clock', 'clock', '/')
    (params,) = first['parameters']
    # No runner is there to unpause it; only an external controller in lockstep waits.
    assert params.pop('start_paused') is (clock == 'lockstep' and controller == 'external')
    assert params == {k: list(v) if isinstance(v, tuple) else v
                      for k, v in plan.clock_params.items() if k != 'start_paused'}
    assert params['real_time_factor'] == 2.5 and params['mode'] == clock
    by_role = {launch.name: launch.role for launch in scenario.nodes()}
    for node in nodes[1:]:
        if node['name'] == SETPOINT_NODE:
            assert controller == 'external'
            values = node['parameters'][0]
            assert values['use_sim_time'] is True
            assert values.get('lockstep', False) == (clock == 'lockstep')
            if clock == 'lockstep':
                assert values['lockstep_after'] == list(plan.external_after)
            continue
        role = by_role[node['name']]
        extra = node['parameters'][-1]
        assert extra == {k: list(v) if isinstance(v, tuple) else v
                         for k, v in plan.node_params[role].items()}
        assert extra['use_sim_time'] is True
    names = [n['name'] for n in nodes]
    assert ('controller' in names) == (controller == 'builtin')
    assert (SETPOINT_NODE in names) == (controller == 'external')
