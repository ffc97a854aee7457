"""
Property-based fuzzing (hypothesis): params files, run-time parameter changes, command lines.

The properties are the product's rules for a user's mistake: never a
traceback, one clear ``error:`` line and exit status 2 at start, and a
running node keeps its old value when a change is refused.

- Params files: random YAML (wrong types, unknown keys, nesting, huge
  numbers, empty documents, non-mappings) given to the installed
  ``tank_plant``; it must exit 2 with one error line, or run (then SIGINT
  ends it with 0).
- Run-time changes: random values of every declared parameter of a plant,
  sensor, controller and signal node (in-process, their own context);
  a refused one leaves the value, an accepted one is the value in force,
  and the node still reports its health.
- ``simulate`` and ``loop --offline`` command lines from a vocabulary of
  options and random tokens, in-process: exit 0, 1 or 2, never an
  exception; with 2 the last line of stderr is one ``error:`` line.
"""

import contextlib
import io
import math
import signal
import subprocess
import tempfile
import threading

from conftest import installed
from dynsim_ros.cli import loop as loop_cli
from dynsim_ros.cli import simulate as simulate_cli
from dynsim_ros.nodes.controller_node import ControllerNode
from dynsim_ros.nodes.plant_node import PlantNode
from dynsim_ros.nodes.sensor_node import SensorNode
from dynsim_ros.nodes.signal_node import SignalNode
from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
import rclpy
from rclpy.parameter import Parameter
import yaml

KNOWN = ['area', 'resistance', 'outflow_model', 'max_level', 'initial_level', 'max_inflow',
         'integrator', 'step_size', 'input_policy', 'input_timeout', 'failsafe_inputs',
         'inflow.fault', 'inflow.fault_rate', 'publish_every']

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 1e-320, 0.0, -0.0, 0.5, 2.0]),
    st.text(max_size=8), st.sampled_from(['rk4', 'zoh', 'sqrt', 'stuck', 'nan', '.inf', '']))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=5), inner, max_size=3)),
    max_leaves=6)
names = st.one_of(st.sampled_from(KNOWN), st.text(min_size=1, max_size=10))
blocks = st.dictionaries(names, values, max_size=4)
documents = st.one_of(
    st.builds(lambda b: {'/**': {'ros__parameters': b}}, blocks),
    st.builds(lambda b: {'tank': {'ros__parameters': b}}, blocks),
    st.builds(lambda b: {'/**': b}, blocks),
    values)


def _one_error_line(stderr, prog):
    """Assert that ``stderr`` ends with exactly one ``prog: error:`` line and has no traceback."""
    assert 'Traceback' not in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert lines and lines[-1].startswith(f'{prog}: error: '), stderr
    assert sum(ln.startswith(f'{prog}: error: ') for ln in lines) == 1, stderr


@pytest.mark.ros
@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(document=documents, raw=st.booleans())
def test_random_params_file_exit_2_with_one_line_or_runs(tmp_path_factory, document, raw):
    """A random params file: one error line and status 2, or a node that runs and stops 0."""
    path = tmp_path_factory.mktemp('fuzz') / 'params.yaml'
    text = yaml.safe_dump(document) if not raw else yaml.safe_dump(document)[:-3] + ': ['
    path.write_text(text)
    proc = subprocess.Popen([installed('tank_plant'), '--ros-args', '--params-file', str(path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    guard = threading.Timer(60.0, proc.kill)
    guard.start()
    lines = []
    try:
        for line in proc.stderr:           # until the start-up line or the end
            lines.append(line)
            if 'tank plant: integrator' in line:
                proc.send_signal(signal.SIGINT)
                rest = proc.stderr.read()
                assert proc.wait() == 0 and 'Traceback' not in rest, rest
                return
        proc.wait()
    finally:
        guard.cancel()
    err = ''.join(lines)
    assert proc.returncode == 2, (text, err)
    _one_error_line(err, 'tank_plant')


def _parameter(name, value):
    """Return an rclpy Parameter for ``value``, or None when rclpy cannot carry it."""
    try:
        return Parameter(name, value=value)
    except (TypeError, ValueError):
        return None


ros_values = st.one_of(
    st.booleans(), st.integers(-2**63, 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.integers(-10, 10), max_size=3), st.lists(st.text(max_size=3), max_size=3),
    st.sampled_from(['rk4', 'euler', 'zoh', 'stuck', 'loss', 'offset', 'pid', 'hold', '']))


@pytest.fixture(scope='module')
def nodes():
    """Yield one plant (with its fault parameters), sensor, controller and signal node."""
    context = rclpy.Context()
    rclpy.init(context=context)
    made = [PlantNode('tank', node_name='fuzz_tank', context=context),
            SensorNode('fuzz_sensor', context=context),
            ControllerNode(context=context), SignalNode(context=context)]
    yield made
    for node in made:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.mark.ros
@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_random_run_time_changes_keep_or_take_the_value(nodes, data):
    """Any change of any declared parameter: refused (old value stays) or in force."""
    node = data.draw(st.sampled_from(nodes))
    names = sorted(n for n in node._parameters if n != 'use_sim_time')
    name = data.draw(st.sampled_from(names))
    param = _parameter(name, data.draw(ros_values))
    if param is None:
        return
    before = node.get_parameter(name).value
    try:
        result = node.set_parameters([param])[0]
    except Exception as err:  # noqa: B902 - the property is "no exception"
        pytest.fail(f'{node.get_name()}: {name} = {param.value!r} raised {err!r}')
    after = node.get_parameter(name).value
    if result.successful:
        assert _same(after, param.value), (name, param.value, after)
    else:
        assert _same(after, before), (name, param.value, before, after)
        assert result.reason and ('parameter' in result.reason or name in result.reason), \
            result.reason
    if isinstance(node, PlantNode):
        node.health()


def _same(a, b):
    """Return whether two parameter values are equal (NaN equal to NaN, lists elementwise)."""
    if isinstance(a, (list, tuple)) or hasattr(a, 'tolist'):
        a, b = list(a), list(b)
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


tokens = st.one_of(
    st.sampled_from(['tank', 'two_tank', 'table', 'aircraft_pitch', 'lti', 'all', 'submarine',
                     '--integrator', 'rk4', 'euler', 'rk9', '--step-size', '0.01', '0', '-1',
                     'nan', 'inf', '1e308', '--duration', '0.5', '--input', 'inflow=const:1e-3',
                     'inflow=step:0', 'u=sine:1,2,3', '--set', 'area=2', 'area=-1', 'a=[1,2]',
                     '--input-policy', 'exact', 'hold', 'subframe', '--allow-unstable',
                     '--params-file', '/nonexistent.yaml', '--csv', '/nonexistent/x.csv',
                     '--transport', 'none', 'sample', '--strict', '--', '-h']),
    st.text(max_size=6))


def _run_cli(main, argv):
    """Run a CLI ``main`` in-process in a scratch directory; return ``(status, stderr)``."""
    err, out = io.StringIO(), io.StringIO()
    # In a scratch directory: a random '--csv NAME' writes NAME where the CLI runs.
    with tempfile.TemporaryDirectory() as scratch, contextlib.chdir(scratch), \
            contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            status = main(argv)
        except SystemExit as exit_:
            status = exit_.code if isinstance(exit_.code, int) else 2
    return status, err.getvalue()


def _bounded(argv):
    """Return ``argv`` with every duration and step size kept to a short run."""
    out = list(argv)
    for i, arg in enumerate(out[:-1]):
        if arg == '--duration':
            out[i + 1] = '0.5'
        if arg == '--step-size' and out[i + 1] not in ('0', '-1', 'nan', 'inf'):
            out[i + 1] = '0.01'
    return out


@settings(max_examples=120, deadline=None)
@given(argv=st.lists(tokens, max_size=7))
def test_random_simulate_command_lines(argv):
    """``simulate``: status 0, 1 or 2, one error line with 2, no exception."""
    status, err = _run_cli(simulate_cli.main, _bounded(argv))
    assert status in (0, 1, 2), (argv, status, err)
    if status == 2 and '-h' not in argv:
        _one_error_line(err, 'simulate')


@settings(max_examples=60, deadline=None)
@given(argv=st.lists(tokens, max_size=5))
def test_random_loop_offline_command_lines(argv):
    """``loop --offline``: 0, 1 or 2 (3 only for an online run), never an exception."""
    argv = ['--offline', '--duration', '0.5'] + [a for a in argv if a != '--duration']
    status, err = _run_cli(loop_cli.main, argv)
    assert status in (0, 1, 2), (argv, status, err)
    assert 'Traceback' not in err
    if status == 2 and '-h' not in argv:
        assert 'loop: error: ' in err, err
