"""
The launch files start what the ``loop`` runner starts, checked without launch_ros.

launch and launch_ros are not installed here, so each
``launch/<scenario>.launch.py`` is parsed with :mod:`ast`: it must declare
the launch arguments of :mod:`dynsim_ros.loop.online.launching` and build its nodes
from :func:`~dynsim_ros.loop.online.launching.launch_nodes` for its own scenario.
That function is ROS-free and is checked here for every argument against
the scenario (the nodes, names, namespace, remaps and parameters files the
runner uses) and the clock plan.
"""

import ast
import inspect
import os
import pathlib

from conftest import share
from dynsim_ros.loop.online import launching
from dynsim_ros.loop.online.launching import LAUNCH_ARGUMENTS, launch_nodes, SETPOINT_NODE
from dynsim_ros.loop.scenario import clocked
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES
import pytest

LAUNCH = pathlib.Path(__file__).resolve().parent.parent / 'launch'

#: Keyword arguments of launch_ros.actions.Node that launch_nodes may give.
NODE_KEYWORDS = {'package', 'executable', 'name', 'namespace', 'parameters', 'remappings',
                 'output', 'arguments', 'ros_arguments', 'exec_name', 'respawn'}


def _functions(tree):
    """Return ``{name: FunctionDef}`` of a module's top-level functions."""
    return {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_launch_file_returns_the_recipe_of_its_own_scenario(name):
    """Each launch file: generate_launch_description() is launch_description(<its scenario>)."""
    tree = ast.parse((LAUNCH / f'{name}.launch.py').read_text())
    imports = {(node.module, alias.name) for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) for alias in node.names}
    assert imports == {('dynsim_ros.loop.online.launching', 'launch_description')}
    funcs = _functions(tree)
    assert set(funcs) == {'generate_launch_description'}
    [body] = [s for s in funcs['generate_launch_description'].body
              if not isinstance(s, ast.Expr)]
    assert ast.unparse(body) == f"return launch_description('{name}')"


def test_launch_description_declares_the_arguments_and_a_node_per_entry():
    """The one recipe: every launch argument declared, a Node per launch_nodes entry."""
    tree = ast.parse(inspect.getsource(launching.launch_description))
    imports = {(node.module, alias.name) for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) for alias in node.names}
    assert imports == {('launch', 'LaunchDescription'),
                       ('launch.actions', 'DeclareLaunchArgument'),
                       ('launch.actions', 'OpaqueFunction'),
                       ('launch.substitutions', 'LaunchConfiguration'),
                       ('launch_ros.actions', 'Node')}
    text = ast.unparse(tree)
    assert 'DeclareLaunchArgument(arg, default_value=default, description=meaning)' in text
    assert 'for arg, default, meaning in LAUNCH_ARGUMENTS' in text
    assert 'OpaqueFunction(function=nodes)' in text
    assert 'LaunchConfiguration(arg).perform(context) for arg, _, _ in LAUNCH_ARGUMENTS' in text
    assert 'Node(**kwargs) for kwargs in launch_nodes(scenario_name, **values)' in text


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
    ('real_time_factor', '2', "real_time_factor:='2' is not allowed with clock:=none: it "
     'paces clock:=paced only'),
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
    rate = 2.5 if clock == 'paced' else 1.0
    plan = clocked.plan(scenario, clock=clock, real_time_factor=rate, controller=controller)
    nodes = launch_nodes('table', clock=clock, real_time_factor=str(rate), controller=controller)
    first = nodes[0]
    assert (first['executable'], first['name'], first['namespace']) == ('clock', 'clock', '/')
    (params,) = first['parameters']
    # No runner is there to unpause it; only an external controller in lockstep waits.
    assert params.pop('start_paused') is (clock == 'lockstep' and controller == 'external')
    assert params == {k: list(v) if isinstance(v, tuple) else v
                      for k, v in plan.clock_params.items() if k != 'start_paused'}
    assert params['real_time_factor'] == rate and params['mode'] == clock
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
