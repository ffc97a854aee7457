"""
One plant setup and one plant registry, seen from every consumer.

The same bad plant configuration is refused with the same message by the
plant node at start, by ``simulate`` and by ``loop --offline``; the
installed plant executables and ``simulate``'s choices are the plant
registry.  The ROS-free promises of the setup itself are in
``test_plant_setup_core.py``.
"""

from concurrent.futures import ThreadPoolExecutor
import subprocess

from conftest import INSTALL, installed
from dynsim_ros.cli.simulate import build_parser
from dynsim_ros.models import MODELS
from dynsim_ros.nodes import plant_node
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
