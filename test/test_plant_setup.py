"""
One plant setup and one plant registry, seen from every consumer.

The same bad plant configuration is refused with the same message by the
plant node at start, by ``simulate`` and by ``loop --offline``; the
stability check linearises a nonlinear plant about the inputs in force at
``t = 0`` (failsafe inputs for a node, the input functions for an open-loop
run); the installed plant executables and ``simulate``'s choices are the
plant registry.
"""

from concurrent.futures import ThreadPoolExecutor
import math
import subprocess

from conftest import INSTALL, installed
from dynsim_ros.cli.simulate import build_parser
from dynsim_ros.models import make_model, MODELS
from dynsim_ros.nodes import plant_node
from dynsim_ros.numerics.integrators import IntegratorError, make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.settings.plant_setup import setup_plant
import pytest

#: Bad plant blocks, with words their one message must hold.  The tank is
#: made stiff (tau = A R = 1e-4 s) so that the scenario's sample times
#: (0.05 s) stay whole multiples of the unstable step.
CASES = {
    'failsafe_out_of_range': (
        {'failsafe_inputs': '[-1.0]'},
        ["parameter 'failsafe_inputs' = [-1.0] is not allowed",
         "values within each input's range (inflow: [0, 10])"]),
    'unstable_step': (
        {'area': '0.01', 'resistance': '0.01', 'outflow_model': 'linear',
         'integrator': 'rk4', 'step_size': '0.05', 'input_policy': 'hold'},
        ["step_size 0.05 s is unstable for 'rk4' on 'tank'", 'allow_unstable']),
    'policy_needs_realtime_method': (
        {'integrator': 'rk4', 'input_policy': 'subframe'},
        ["input policy 'subframe' needs a real-time-compatible integrator, but 'rk4'"]),
}

#: The real-axis stability limit of the classical RK4 method, |lambda h| <= 2.7853.
RK4_REAL_LIMIT = 2.785293563


def _params_file(tmp_path, name, values):
    """Write a plant block keyed ``/**/tank`` (node, simulate and scenario alike)."""
    path = tmp_path / f'{name}.yaml'
    body = ''.join(f'    {k}: {v}\n' for k, v in values.items())
    path.write_text('/**/tank:\n  ros__parameters:\n' + body)
    return str(path)


def _error(proc, prefix):
    """Return the message of the one error line ``<prefix>: error: <message>``."""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    head = f'{prefix}: error: '
    assert lines[0].startswith(head), lines[0]
    return lines[0][len(head):]


def _run(argv):
    """Run a command; return the completed process."""
    return subprocess.run(argv, capture_output=True, text=True, timeout=120)


@pytest.mark.ros
@pytest.mark.parametrize('case', list(CASES))
def test_same_refusal_everywhere(tmp_path, case):
    """The plant node at start, simulate and loop --offline refuse alike, in the same words."""
    values, words = CASES[case]
    path = _params_file(tmp_path, case, values)
    argvs = [[installed('tank_plant'), '--ros-args', '--params-file', path],
             [installed('simulate'), 'tank', '--params-file', path, '--duration', '1'],
             [installed('loop'), 'tank', '--offline', '--params-file', path]]
    with ThreadPoolExecutor(max_workers=3) as pool:
        node, simulate, loop = pool.map(_run, argvs)
    messages = {'node': _error(node, 'tank_plant'), 'simulate': _error(simulate, 'simulate'),
                'loop': _error(loop, 'loop')}
    assert messages['loop'].startswith('tank: ')
    messages['loop'] = messages['loop'][len('tank: '):]
    assert len(set(messages.values())) == 1, messages
    for word in words:
        assert word in messages['node'], messages['node']
    if case == 'unstable_step':
        quoted = float(messages['node'].split('largest stable step is ')[1].split(' s')[0])
        assert quoted == pytest.approx(RK4_REAL_LIMIT * 1e-4, rel=1e-3)


def _sqrt_tank_euler_limit(area, inflow):
    """Return Euler's largest stable step for a sqrt-law tank settling at ``inflow``."""
    c = 8.5484e-4                                       # the tank's default coefficient
    level = (inflow / c) ** 2
    return 2.0 / (c / (2.0 * math.sqrt(level)) / area)


def test_operating_point_is_the_inputs_at_start():
    """A sqrt tank starting empty is judged about its failsafe inflow, or its input at t = 0."""
    values = {'outflow_model': 'sqrt', 'initial_level': 0.0, 'area': 0.1,
              'integrator': 'euler', 'step_size': 10.0}
    # Zero inflow: an empty sqrt tank is neutral, no step limit.
    assert math.isinf(setup_plant('tank', values).report.max_step)
    limit = _sqrt_tank_euler_limit(0.1, 1e-3)
    node = setup_plant('tank', {**values, 'failsafe_inputs': (1e-3,)})
    assert node.report.max_step == pytest.approx(limit, rel=1e-3)
    assert list(node.failsafe) == [1e-3] and list(node.operating_input) == [1e-3]
    offline = setup_plant('tank', {**values, 'input_policy': 'exact'},
                          inputs=lambda model: (lambda t: [1e-3]))
    assert offline.report.max_step == node.report.max_step


def test_refusals_of_the_recipe():
    """Reserved names, failsafe length and an unknown plant are refused with their reason."""
    with pytest.raises(ValueError, match="'input_names'.*not topics of the node"):
        setup_plant('lti', {'a': (-1.0,), 'b': (1.0,), 'c': (1.0,), 'd': (0.0,),
                            'input_names': ('state',)})
    with pytest.raises(ValueError, match='one value per input'):
        setup_plant('tank', {'failsafe_inputs': (1.0, 2.0)})
    with pytest.raises(ValueError, match='valid plants: tank'):
        setup_plant('boiler', {})
    with pytest.raises(ValueError, match="'exact' needs the input"):
        setup_plant('tank', {'input_policy': 'exact'})


def test_unstable_step_allowed_gives_one_warning():
    """An allowed unstable step sets up, and its warning is the stability message."""
    setup = setup_plant('tank', {'integrator': 'euler', 'step_size': 3000.0,
                                 'allow_unstable': True})
    assert not setup.report.stable
    assert setup.warning.startswith(setup.report.message)
    assert 'largest stable step is 2400 s' in setup.warning
    assert setup_plant('tank', {}).warning == ''


def test_model_and_method_change_together():
    """Simulation.replace checks the combination after the change, not each half."""
    pitch = make_model('aircraft_pitch')
    sim = Simulation(pitch, make_integrator('rk4'), make_policy('hold'), 0.01)
    linear = make_model('aircraft_pitch', {'elevator_limit': 0.0})
    with pytest.raises(IntegratorError):
        sim.replace_integrator(make_integrator('zoh'))     # zoh cannot take the old model
    sim.replace(model=linear, integrator=make_integrator('zoh'))
    assert sim.model is linear and sim.integrator.name == 'zoh'


def test_simulate_choices_are_the_registry():
    """The PLANT choices of simulate are the plant registry, in its order."""
    action = next(a for a in build_parser()._actions if a.dest == 'plant')
    assert tuple(action.choices) == tuple(MODELS)


def test_installed_plant_executables_are_the_registry():
    """One installed ``<plant>_plant`` per registered plant, and an entry point for each."""
    lib = INSTALL / 'lib' / 'dynsim_ros'
    assert {p.name for p in lib.glob('*_plant')} == {f'{name}_plant' for name in MODELS}
    for name in MODELS:
        assert callable(getattr(plant_node, f'main_{name}'))
        assert f'main_{name}' in plant_node.__all__
    assert not hasattr(plant_node, 'main_boiler')
