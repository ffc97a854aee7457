"""The ``clock`` executable over real DDS, and a plant under it (paced, paused, stepped)."""

import signal
import statistics
import subprocess
import time

from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.nodes.service_calls import call
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.ros

MS = 1_000_000


def start(executable, *ros_args):
    """Start an installed executable with ROS arguments; output captured."""
    return subprocess.Popen([installed(executable), '--ros-args', *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc, timeout=10.0):
    """SIGINT a process; return ``(status, output)``."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        return None, out
    return proc.returncode, out


def ns(stamp):
    """Return a builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Observer:
    """An in-process node recording /clock, a plant's state and /diagnostics."""

    def __init__(self, plant_ns='/clk'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('clock_test_observer', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.ticks, self.states, self.diags = [], [], {}
        self.node.create_subscription(Clock, '/clock', self._on_tick, 1000)
        self.node.create_subscription(
            JointState, f'{plant_ns}/state', lambda m: self.states.append(ns(m.header.stamp)),
            1000)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.inflow = self.node.create_publisher(Float64, f'{plant_ns}/inflow', 10)

    def _on_tick(self, msg, info):
        # When the clock published the tick [s, system clock]: its pacing, without the
        # delivery delay a loaded machine adds to the arrival.
        self.ticks.append((info['source_timestamp'] * 1e-9, ns(msg.clock)))

    def _on_diag(self, msg):
        for status in msg.status:
            self.diags[status.name] = (status.level, status.message,
                                       {kv.key: kv.value for kv in status.values})

    def spin_until(self, condition, timeout, what):
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out waiting for {what}')
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until_quiet(self, count, quiet, timeout):
        """Spin until ``count()`` has not changed for ``quiet`` s; False after ``timeout``."""
        deadline = time.monotonic() + timeout
        last, since = count(), time.monotonic()
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)
            if count() != last:
                last, since = count(), time.monotonic()
            elif time.monotonic() - since >= quiet:
                return True
        return False

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, srv_type, name, request, timeout=20.0):
        """Call a service; a repeatable request is sent again while unanswered."""
        client = self.node.create_client(srv_type, name)
        self.spin_until(client.service_is_ready, timeout, f'service {name}')
        if srv_type is Trigger:     # ~/step: each request steps again
            future = client.call_async(request)
            self.spin_until(future.done, timeout, f'answer of {name}')
            return future.result()
        return call(lambda: client.call_async(request),
                    lambda dt: self.executor.spin_once(timeout_sec=dt), timeout, name)

    def set_rtf(self, value):
        param = Parameter(name='real_time_factor', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        return self.call(SetParameters, '/clock/set_parameters',
                         SetParameters.Request(parameters=[param])).results[0]

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def observer():
    obs = Observer()
    yield obs
    obs.close()


def _rate(ticks, since, chunk=0.25):
    """
    Return simulated s per wall s over the ticks published after ``since`` [s, system].

    The median over ``chunk`` s pieces of the window: a stall the clock catches up after
    (a loaded machine at start-up) moves one piece, not the figure.
    """
    window = [(w, t) for w, t in ticks if w >= since]
    rates, first = [], 0
    for i, (w, _) in enumerate(window):
        if w - window[first][0] >= chunk:
            (w0, t0), (w1, t1) = window[first], window[i]
            rates.append((t1 - t0) * 1e-9 / (w1 - w0))
            first = i
    assert len(rates) >= 3, f'{len(window)} ticks in the window: too few to measure a rate'
    return statistics.median(rates)


def test_paced_ticks_every_step_and_rate_changes_without_a_jump(observer):
    clock = start('clock', '-p', 'real_time_factor:=2.0')
    try:
        observer.spin_until(lambda: len(observer.ticks) > 20, 20.0, 'the first ticks')
        observer.spin_for(1.5)
        slow = _rate(observer.ticks, observer.ticks[5][0])
        result = observer.set_rtf(10.0)
        assert result.successful, result.reason
        changed = time.time()
        observer.spin_for(1.5)
        fast = _rate(observer.ticks, changed + 0.2)
        refused = observer.set_rtf(0.0)
    finally:
        status, out = stop(clock)
    assert status == 0, out
    times = [t for _, t in observer.ticks]
    steps = {b - a for a, b in zip(times, times[1:])}
    assert steps == {10 * MS}, 'every tick one step_size after the previous one'
    assert times[0] % (10 * MS) == 0
    # Bounds that hold on a loaded 2-core machine (the accuracy is a benchmark).
    assert 1.2 < slow < 2.2
    assert 4.0 < fast < 10.5
    assert not refused.successful and 'real_time_factor' in refused.reason


def test_step_gives_exact_plant_frames_and_a_paused_clock_nothing(observer):
    clock = start('clock', '-p', 'start_paused:=true', '-p', 'step_frames:=7',
                  '-p', 'start_time:=1.0')
    plant = start('tank_plant', '-r', '__ns:=/clk', '-p', 'use_sim_time:=true',
                  '-p', 'input_timeout:=1.0', '-p', 'diagnostics_period:=0.2')
    try:
        observer.spin_until(lambda: observer.inflow.get_subscription_count() > 0, 20.0,
                            'the plant')
        observer.inflow.publish(Float64(data=0.001))
        observer.spin_for(0.5)
        paused = observer.call(SetBool, '/clock/pause', SetBool.Request(data=True))
        # The first step starts the plant: it anchors at the first tick it reads (its
        # /clock subscription keeps the latest tick only, so a burst may be one reading).
        # A plant whose /clock subscription matched late misses a step: step again then.
        observer.spin_until(lambda: observer.node.count_subscribers('/clock') >= 2, 20.0,
                            "the plant's /clock subscription")
        answer = observer.call(Trigger, '/clock/step', Trigger.Request())
        for _ in range(5):
            observer.spin_for(1.0)
            if observer.states:
                break
            observer.call(Trigger, '/clock/step', Trigger.Request())
        assert observer.states, 'the plant never ran under the stepped clock'
        observer.spin_for(0.5)
        counts = [len(observer.states)]
        for _ in range(2):
            observer.call(Trigger, '/clock/step', Trigger.Request())
            observer.spin_until(lambda: len(observer.states) >= counts[-1] + 7, 10.0,
                                'seven frames')
            observer.spin_for(1.5)        # paused: longer than input_timeout of wall time
            counts.append(len(observer.states))
        diag = observer.diags.get('/clk/tank: plant')
    finally:
        status_p, out_p = stop(plant)
        status_c, out_c = stop(clock)
    assert status_p == 0 and status_c == 0, out_p + out_c
    assert paused.success and paused.message.startswith('already paused at 1 s')
    assert answer.success and answer.message == 'stepped 7 tick(s): 1 s to 1.06 s'
    assert counts[1] - counts[0] == 7 and counts[2] - counts[1] == 7, \
        'a step of 7 ticks: exactly 7 plant frames, and none while paused'
    assert diag is not None
    _, _, values = diag
    assert values['input_stale.inflow'] == 'false', 'paused time does not age the input'
    assert values['mode'] == 'running'
    ticks = [t for _, t in observer.ticks]
    assert ticks == [1_000 * MS + k * 10 * MS for k in range(len(ticks))]
    assert len(ticks) % 7 == 0 and len(ticks) >= 21
    assert observer.states[-14:] == ticks[-14:], 'the last two steps: a frame per tick'


def test_plant_started_after_the_clock_survives_a_clock_restarted_from_zero(observer):
    # The first clock starts at 1000 s: the plant may discover the restarted clock only
    # seconds after it started (DDS discovery of a new process), and its time must still
    # be behind the first clock's then.
    clock = start('clock', '-p', 'start_time:=1000.0')
    plant = start('tank_plant', '-r', '__ns:=/clk', '-p', 'use_sim_time:=true',
                  '-p', 'diagnostics_period:=0.2')
    second = None
    try:
        observer.spin_until(lambda: len(observer.states) > 50, 20.0, 'plant frames')
        refused = observer.call(Trigger, '/clock/step', Trigger.Request())
        assert stop(clock)[0] == 0
        quiet = observer.spin_until_quiet(lambda: len(observer.states), 0.5, 10.0)
        assert quiet, 'plant frames keep coming after the clock stopped'
        before = len(observer.states)
        last = observer.states[-1]
        second = start('clock')
        observer.spin_until(lambda: len(observer.states) > before + 30, 30.0,
                            'frames under the restarted clock')
        try:
            observer.spin_until(
                lambda: observer.diags.get('/clk/tank: plant', (0, '', {}))[2].get(
                    'clock_jumps_back') not in (None, '0'), 30.0, 'the jump in the diagnostics')
        except AssertionError as err:
            status_p, out_p = stop(plant)
            raise AssertionError(f"{err}; the plant's last status: "
                                 f"{observer.diags.get('/clk/tank: plant')}; exit status "
                                 f'{status_p}, output:\n{out_p}') from None
        after = observer.states[before:]
    finally:
        status_p, out_p = stop(plant)
        if second is not None:
            stop(second)
    assert status_p == 0, out_p
    assert not refused.success and 'not paused' in refused.message
    assert after[0] < last, 'the plant follows the new clock from its start'
    steps = {b - a for a, b in zip(after, after[1:])}
    assert steps == {10 * MS}
    assert 'went backwards' in out_p


def test_lockstep_waits_for_a_participant_then_times_out(observer):
    answered = []
    pub = observer.node.create_publisher(Float64, '/ls/x', 100)

    def on_tick(msg):
        if ns(msg.clock) < 200 * MS and ns(msg.clock) not in answered:
            answered.append(ns(msg.clock))
            pub.publish(Float64(data=0.0))
    observer.node.create_subscription(Clock, '/clock', on_tick, 1000)
    clock = start('clock', '-p', 'mode:=lockstep', '-p', "participants:=['/ls/x:0.01']",
                  '-p', 'lockstep_timeout:=0.3', '-p', 'diagnostics_period:=0.2')
    try:
        observer.spin_until(lambda: len(answered) == 20, 30.0, 'twenty answered ticks')
        observer.spin_for(1.5)
        waiting = max(t for _, t in observer.ticks)
        diag = observer.diags['/clock: clock']
    finally:
        status, out = stop(clock)
    assert status == 0, out
    assert waiting == 200 * MS, 'tick 21 waits for the 21st message'
    assert 'waited 0.3 s for /ls/x (1 message(s) due): still waiting' in out
    assert int(diag[2]['lockstep_timeouts./ls/x']) >= 2
    assert diag[0] == b'\x01' and 'waiting for /ls/x' in diag[1]


def test_lockstep_skip_goes_on_without_the_participant(observer):
    clock = start('clock', '-p', 'mode:=lockstep', '-p', "participants:=['/ls/y:0.05']",
                  '-p', 'lockstep_timeout:=0.05', '-p', 'lockstep_on_timeout:=skip')
    pub = observer.node.create_publisher(Float64, '/ls/y', 10)
    try:
        observer.spin_until(lambda: len(observer.ticks) > 12, 30.0, 'ticks without answers')
    finally:
        status, out = stop(clock)
        observer.node.destroy_publisher(pub)
    assert status == 0, out
    assert 'skipping them' in out
    times = [t for _, t in observer.ticks]
    assert times[:12] == [k * 10 * MS for k in range(12)]


@pytest.mark.parametrize('args, text', [
    (['-p', 'mode:=fast'], "parameter 'mode' = 'fast' is not allowed: one of 'paced', "
                           "'lockstep'"),
    (['-p', "participants:=['x']"], "parameter 'participants' entry 'x' is not allowed"),
    (['-p', 'real_time_factor:=0.0'], "parameter 'real_time_factor' = 0.0 is not allowed"),
    (['-p', 'use_sim_time:=true'], "parameter 'use_sim_time' = True is not allowed"),
])
def test_bad_parameters_are_one_line_and_status_2(args, text):
    proc = start('clock', *args)
    status, out = proc.wait(20.0), proc.stdout.read()
    assert status == 2, out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert lines == [f'clock: error: {text}' + lines[0].split(text, 1)[1]]
    assert 'Traceback' not in out
