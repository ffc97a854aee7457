"""
The ``fmu`` plant node: as ``simulate fmu`` frame for frame, parameters, stop time, bad FMUs.

The node runs in-process under the test's ``/clock`` (``plant_harness``);
the executables run as a user starts them for the start-up line and the
refusals.
"""

from concurrent.futures import ThreadPoolExecutor
import signal
import subprocess
import time

from conftest import installed
from dynsim_ros.cli import simulate
from dynsim_ros.models.tank import Tank
from dynsim_ros.nodes import service_calls
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
import numpy as np
from plant_harness import drive, Harness, T0
import pytest
from rclpy.parameter import Parameter

pytestmark = [pytest.mark.ros, pytest.mark.usefixtures('ros_module')]

H = 0.05
FRAMES = 30
#: The inflow [m^3/s]: 1e-3 from the start, 4e-3 from frame 11 (a step inside frame 10).
CHANGES = {0: 1e-3, 11: 4e-3}
SPEC = 'step:0.001,0.004,0.525'
TANK = {'area': 0.01, 'resistance': 400.0, 'initial_level': 0.2}


def _simulate(tmp_path, path, integrator, policy='hold'):
    """Return the CSV of ``simulate fmu`` as ``(header, rows)``."""
    csv = tmp_path / 'out.csv'
    argv = ['fmu', '--set', f'fmu_path={path}', '--integrator', integrator, '--step-size',
            str(H), '--duration', str(FRAMES * H), '--input', f'inflow={SPEC}',
            '--input-policy', policy, '--csv', str(csv)]
    for name, value in TANK.items():
        argv += ['--set', f'{name}={value}']
    assert simulate.main(argv) == 0
    lines = csv.read_text().splitlines()
    return lines[0].split(','), np.array([[float(v) for v in line.split(',')]
                                          for line in lines[1:]])


@pytest.mark.parametrize('variant, integrator', [
    ('tank_me', 'rk4'), ('tank_me', 'rk3_rt'), ('tank_cs', 'fmu_cosimulation'),
    ('tank3_me', 'ab3'), ('tank3_cs', 'fmu_cosimulation')])
def test_node_under_simulated_clock_equals_simulate(fmus, tmp_path, variant, integrator):
    """Every published state and output equals ``simulate fmu`` to 1e-12."""
    header, rows = _simulate(tmp_path, fmus[variant], integrator)
    assert header == ['t', 'level', 'outflow', 'spill']
    harness = Harness('fmu', {'fmu_path': fmus[variant], 'integrator': integrator,
                              'step_size': H, **TANK})
    try:
        drive(harness, {'inflow': CHANGES}, H, FRAMES)
        topics = harness.node.value_topics
        assert topics == ('level', 'outflow', 'spill')
        harness.spin_until(lambda: all(len(harness.values[n]) >= FRAMES + 1 for n in topics),
                           what='every value topic')
        assert harness.stamps() == [T0 + k * round(H * 1e9) for k in range(FRAMES + 1)]
        for i, name in enumerate(header[1:], start=1):
            np.testing.assert_allclose(harness.values[name][:FRAMES + 1], rows[:, i],
                                       rtol=0, atol=1e-12, err_msg=name)
        assert rows[-1, 1] - rows[0, 1] > 1e-3  # the level rose
        if variant.endswith('_me'):
            np.testing.assert_allclose(np.array(harness.positions())[:, 0], rows[:, 1],
                                       rtol=0, atol=1e-12)
        else:
            assert harness.positions()[0] == []  # the FMU keeps its own state
        values = dict(harness.node.health()[2])
        assert values['integrator'] == integrator
    finally:
        harness.close()


def test_a_tunable_parameter_change_applies_at_the_next_step_computed(fmus):
    """``area`` changed after frame 10: frame 11 is already computed, frame 12 on use it."""
    harness = Harness('fmu', {'fmu_path': fmus['tank_me'], 'step_size': H, **TANK})
    h_ns = round(H * 1e9)
    try:
        harness.set_input('inflow', 2e-3)
        for k in range(11):
            harness.frame(T0 + k * h_ns)
        result = harness.node.set_parameters([Parameter('area', value=0.02)])[0]
        assert result.successful, result.reason
        refused = harness.node.set_parameters([Parameter('initial_level', value=0.3)])[0]
        assert not refused.successful  # a fixed parameter
        refused = harness.node.set_parameters([Parameter('fmu_path', value=fmus['tank_cs'])])[0]
        assert not refused.successful  # read-only
        for k in range(11, 21):
            harness.frame(T0 + k * h_ns)
        got = np.array(harness.positions())[:21, 0]
        # The reference: the built-in tank, its area changed at the same step.
        sim = Simulation(Tank(**TANK), make_integrator('rk4'), make_policy('hold'), H)
        expected = [sim.x[0]]
        for k in range(20):
            if k == 11:
                sim.replace_model(Tank(**{**TANK, 'area': 0.02}))
            sim.advance(lambda c: [2e-3])
            expected.append(sim.x[0])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
        unchanged = Simulation(Tank(**TANK), make_integrator('rk4'), make_policy('hold'), H)
        for _ in range(20):
            unchanged.advance(lambda c: [2e-3])
        assert abs(unchanged.x[0] - got[-1]) > 1e-4  # the change mattered
    finally:
        harness.close()


def test_a_cosimulation_parameter_change_applies_to_the_running_fmu(fmus):
    """``area`` set on the running instance after frame 10 (its state stays): zoh reference."""
    harness = Harness('fmu', {'fmu_path': fmus['tank_cs'], 'step_size': H, **TANK})
    h_ns = round(H * 1e9)
    try:
        assert dict(harness.node.health()[2])['integrator'] == 'fmu_cosimulation'
        harness.set_input('inflow', 2e-3)
        for k in range(11):
            harness.frame(T0 + k * h_ns)
        result = harness.node.set_parameters([Parameter('area', value=0.02)])[0]
        assert result.successful, result.reason
        assert not harness.node.set_parameters([Parameter('initial_level', value=0.3)])[0] \
            .successful
        for k in range(11, 21):
            harness.frame(T0 + k * h_ns)
        harness.spin_until(lambda: len(harness.values['level']) >= 21, what='21 levels')
        got = harness.values['level'][:21]
        sim = Simulation(Tank(**TANK), make_integrator('zoh'), make_policy('hold'), H)
        expected = [sim.x[0]]
        for k in range(20):
            if k == 11:
                sim.replace_model(Tank(**{**TANK, 'area': 0.02}))
            sim.advance(lambda c: [2e-3])
            expected.append(sim.x[0])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
        assert harness.reset().success  # resets the FMU, keeps the new area
        assert harness.node.simulation.model.params['area'] == 0.02
    finally:
        harness.close()


def test_a_step_event_puts_the_node_in_its_fault_state(fmus):
    """The FMU asks for event mode once the level passes 1.25 m: fault, ERROR, no more frames."""
    harness = Harness('fmu', {'fmu_path': fmus['step_event'], 'step_size': 1.0})
    try:
        harness.set_input('inflow', 0.01)
        for k in range(3):
            harness.frame(T0 + k * 1_000_000_000)
        harness.set_clock(T0 + 6 * 1_000_000_000)
        harness.spin_until(lambda: harness.node.health()[0] == 2, what='the fault')
        level, message, values = harness.node.health()
        assert 'enter event mode' in message and dict(values)['mode'] == 'fault'
        assert max(harness.positions())[0] < 1.25 + 0.011  # nothing published past the event
    finally:
        harness.close()


def test_the_stop_time_ends_the_plant_in_mode_finished(fmus):
    """A stopTime of 0.5 s: frames 0..10 at 0.05 s, then none, mode finished; reset restarts."""
    harness = Harness('fmu', {'fmu_path': fmus['tank_me_stop'], 'step_size': H})
    h_ns = round(H * 1e9)
    try:
        for k in range(11):
            harness.frame(T0 + k * h_ns)
        harness.set_clock(T0 + 15 * h_ns)
        harness.spin_for(0.2)
        assert harness.stamps() == [T0 + k * h_ns for k in range(11)]
        values = dict(harness.node.health()[2])
        assert values['mode'] == 'finished'
        assert values['simulated_time'] == pytest.approx(0.5)
        assert harness.node.health()[0] == 0  # OK
        assert harness.reset().success  # re-anchored at the clock: frame 0 at T0 + 15 h
        harness.frame(T0 + 16 * h_ns)
        assert harness.stamps()[11:] == [T0 + 15 * h_ns, T0 + 16 * h_ns]
        assert harness.positions()[11] == harness.positions()[0]  # the initial state again
        assert harness.positions()[12] == harness.positions()[1]
        assert dict(harness.node.health()[2])['mode'] == 'running'
    finally:
        harness.close()


def _refused(args):
    """Run ``fmu_plant`` with ``args``, which it must refuse; return (status, output)."""
    proc = subprocess.run([installed('fmu_plant'), '--ros-args', *args], capture_output=True,
                          text=True, timeout=60)
    return proc.returncode, proc.stdout + proc.stderr


def _started(args):
    """Start ``fmu_plant`` with ``args``, stop it after its start-up line; return (status, log)."""
    proc = subprocess.Popen([installed('fmu_plant'), '--ros-args', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if ' plant: integrator ' in line:
            break
    proc.send_signal(signal.SIGINT)
    rest, _ = proc.communicate(timeout=30)
    return proc.returncode, ''.join(lines) + rest


BAD = {
    'missing': 'there is no such file',
    'not_a_zip': 'this file is not one',
    'no_binary': 'a binary for this platform',
    'wrong_guid': 'fmi2Instantiate failed',
    'integer_input': "input 'inflow' is Integer",
    'event_indicator': 'events are not supported',
    'time_event': 'an FMU without time events',
    'collision': "both map to 'outflow'",
}


@pytest.fixture(scope='module')
def started(fmus):
    """Start the executable once per case, in parallel: each bad FMU, none, and two good ones."""
    cases = {name: (_refused, ['-p', f'fmu_path:={fmus[name]}']) for name in BAD}
    cases['none'] = (_refused, [])
    cases['bad_area'] = (_refused, ['-p', f"fmu_path:={fmus['tank_me']}", '-p', 'area:=0.0'])
    cases['tank_me'] = (_started, ['-p', f"fmu_path:={fmus['tank_me']}"])
    cases['tank_cs'] = (_started, ['-p', f"fmu_path:={fmus['tank_cs']}"])
    with ThreadPoolExecutor(max_workers=3) as pool:
        futures = {name: pool.submit(*case) for name, case in cases.items()}
        return {name: future.result() for name, future in futures.items()}


@pytest.mark.parametrize('name', [*BAD, 'none', 'bad_area'])
def test_a_bad_fmu_is_one_error_line_and_exit_status_2(started, name):
    status, text = started[name]
    assert status == 2, text
    assert 'Traceback' not in text
    errors = [line for line in text.splitlines() if 'error:' in line]
    assert len(errors) == 1, text
    assert errors[0].startswith("fmu_plant: error: parameter 'fmu_path' = ")
    words = {'none': 'the path of an FMU file', 'bad_area': 'area = 0.0'}.get(name) or BAD[name]
    assert words in errors[0]


def test_the_start_up_line_says_what_runs_with_units(started):
    status, text = started['tank_me']
    assert status == 0, text
    assert 'fmu plant: integrator rk4, input policy hold' in text
    assert 'inputs inflow [m3/s]; publishing level [m], outflow [m3/s], spill [m3/s]' in text
    assert "and state; FMU 'tank' (FMI 2.0, Model Exchange) from " in text
    status, text = started['tank_cs']
    assert status == 0, text
    assert 'integrator fmu_cosimulation' in text
    assert "FMU 'tank' (FMI 2.0, Co-Simulation) from" in text
    assert 'one doStep of the step per frame, inputs held over the frame' in text


def test_simulate_refuses_a_bad_fmu_with_one_line(fmus, capsys):
    assert simulate.main(['fmu', '--set', f"fmu_path={fmus['no_binary']}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('simulate: error: ')
    assert 'a binary for this platform' in err[0]


@pytest.mark.slow
def test_fmu_plant_in_real_time_as_a_user_runs_it(fmus):
    """``fmu_plant -p fmu_path:=...`` on the system clock: frames, services, diagnostics, stop."""
    from diagnostic_msgs.msg import DiagnosticArray
    from plant_harness import spin_until, stamp_ns
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    from std_srvs.srv import SetBool, Trigger
    proc = subprocess.Popen(
        [installed('fmu_plant'), '--ros-args', '-p', f"fmu_path:={fmus['tank_me']}",
         '-r', '__ns:=/fmu_rt'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = Node('fmu_rt_user')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    states, diagnostics = [], []
    node.create_subscription(JointState, '/fmu_rt/state', states.append, 1000)
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diagnostics.extend(
        s for s in m.status if s.name == '/fmu_rt/fmu: plant'), 10)
    inflow = node.create_publisher(Float64, '/fmu_rt/inflow', 10)
    reset = node.create_client(Trigger, '/fmu_rt/reset')
    pause = node.create_client(SetBool, '/fmu_rt/pause')

    def call(client, request):
        return service_calls.call(lambda: client.call_async(request),
                                  lambda dt: executor.spin_once(timeout_sec=dt), 30.0,
                                  client.srv_name)

    try:
        spin_until(executor, lambda: reset.service_is_ready() and pause.service_is_ready()
                   and inflow.get_subscription_count() > 0, 60, 'the plant to come up')
        assert call(reset, Trigger.Request()).success
        first = len(states)
        for _ in range(3):
            inflow.publish(Float64(data=0.01))
            spin_until(executor, lambda: len(states) >= first + 50, 30, '50 frames')
            first = len(states)
        steps = np.diff([stamp_ns(m.header.stamp) for m in states[-100:]])
        # On the frame grid, 0.01 s apart (more only where a loaded machine slipped).
        assert np.all(steps > 0) and np.all(steps % 10_000_000 == 0)
        assert np.median(steps) == 10_000_000
        assert states[-1].velocity[0] > 0.0  # the inflow fills the tank
        assert call(pause, SetBool.Request(data=True)).success
        spin_until(executor, lambda: bool(diagnostics), 30, 'diagnostics')
        values = {v.key: v.value for v in diagnostics[-1].values}
        assert values['plant'] == 'fmu' and values['integrator'] == 'rk4'
        assert values['mode'] in ('running', 'paused')
        assert 'input_age.inflow' in values
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
        executor.shutdown(timeout_sec=0.0)
        node.destroy_node()
    assert proc.returncode == 0, out
    assert 'Traceback' not in out
