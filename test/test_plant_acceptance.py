"""
Acceptance of the plant executables as a ROS user runs them (issue 3, "Done when").

Every installed plant preset (``config/*.yaml`` but ``scenario_*``) starts
in its console script twice at once, with ``--ros-args --params-file``: in
the root namespace and with ``-r __ns:=/cell1``, on the system clock.  This
test is the user's other shells: a publisher (``ros2 topic pub``), the
subscribers (``ros2 topic echo``, ``/diagnostics``), the parameter services
(``ros2 param set``/``get``) and the ``reset`` and ``pause`` services.

Per instance, in one real-time run: reset (frame 0 = the preset's initial
state), an input step, NaN/inf/out-of-range samples, a valid model
parameter change, four invalid ones, pause and resume, a second reset, then
SIGINT or SIGTERM.  The trajectory from the reset to the parameter change
must equal ``simulate`` (same preset, ``rk4``, 0.01 s, ``--input-policy
hold``) bit for bit, states and Float64 topics, with the step at the frame
where the node's published derivative shows the new input (the step lands
at whatever frame real time gives).
After the change every published derivative and every step must be those
of the new parameter, computed here independently (the plants' equations
and a classical RK-4 written out below), with no gap in the stamps.

Also: start-up refusals (one ``error:`` line, exit status 2, no
traceback) for bad ``-p`` values, a params file with a wrong type or a
negative value (root and namespaced), a malformed and a nonexistent params
file, and arguments only rcl refuses (after rcl's own log line); and
``use_sim_time`` with a test-published ``/clock`` for every plant
(exactly the frames the clock makes due, none while it stands still).
"""

import csv
import math
import pathlib
import signal
import subprocess
import time

from conftest import installed, LOADED_CATCH_UP, share
from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.models import MODELS
from dynsim_ros.nodes.service_calls import RESEND_PERIOD
import numpy as np
from plant_harness import spin_for, spin_until, stamp_ns
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: The node's default frame period [s] and [ns] (the presets do not change it).
H = 0.01
#: Real-time instances catch up stalls of up to 3 s (a loaded machine) instead of
#: slipping, so their stamps stay gap-free.
CATCH_UP = ('-p', f'max_catch_up_frames:={LOADED_CATCH_UP}')
H_NS = 10_000_000

#: The diagnostics keys the node documents (plus three per input).
DIAGNOSTIC_KEYS = {
    'plant', 'mode', 'simulated_time', 'integrator', 'input_policy', 'step_size',
    'max_stable_step', 'stability_margin', 'root_error', 'frames_run', 'late_callbacks',
    'catch_up_frames', 'slips', 'slipped_frames', 'clock_jumps_back', 'lateness_p50',
    'lateness_p99', 'lateness_max', 'compute_mean', 'compute_max', 'real_time_factor',
    'model_health', 'fault'}


# ---------------------------------------------------------------- the plants, written out

def _tank(p, x, u):
    """Return the tank's ``dH/dt`` below its rim."""
    if p['outflow_model'] == 'linear':
        outflow = max(x[0], 0.0) / p['resistance']
    else:
        outflow = p['discharge_coefficient'] * math.sqrt(max(x[0], 0.0))
    return np.array([(u[0] - outflow) / p['area']])


def _two_tank(p, x, u):
    """Return ``(dH1/dt, dH2/dt)`` of the coupled tanks (levels >= 0)."""
    h1, h2 = max(x[0], 0.0), max(x[1], 0.0)
    f12 = (h1 - h2 if p['coupling'] == 'interacting' else h1) / p['resistance12']
    return np.array([(u[0] - f12) / p['area1'], (f12 + u[1] - h2 / p['resistance2']) / p['area2']])


def _table(p, x, u):
    """Return ``(x', x'')`` of the mass-spring-damper driven by force + disturbance."""
    return np.array([x[1], (u[0] + u[1] - p['damping'] * x[1] - p['stiffness'] * x[0])
                     / p['mass']])


def _aircraft(p, x, u):
    """Return the airframe derivatives and the elevator lag's (command within the limit)."""
    a = np.reshape(p['airframe_a'], (3, 3))
    limit = p['elevator_limit']
    command = min(max(u[0], -limit), limit) if limit > 0.0 else u[0]
    airframe = a @ np.asarray(x[:3]) + np.asarray(p['airframe_b']) * x[3]
    return np.append(airframe, (command - x[3]) / p['actuator_time_constant'])


def _lti(p, x, u):
    """Return ``A x + B u`` with the shapes of the name lists."""
    n, m = len(p['state_names']), len(p['input_names'])
    return (np.reshape(p['a'], (n, n)) @ np.asarray(x)
            + np.reshape(p['b'], (n, m)) @ np.asarray(u))


DERIVATIVES = {'tank': _tank, 'two_tank': _two_tank, 'table': _table,
               'aircraft_pitch': _aircraft, 'lti': _lti}


def initial_state(plant, p):
    """Return the initial state a preset ``p`` of ``plant`` gives."""
    return np.array({
        'tank': lambda: [p['initial_level']],
        'two_tank': lambda: [p['initial_level1'], p['initial_level2']],
        'table': lambda: [p['initial_position'], p['initial_velocity']],
        'aircraft_pitch': lambda: [p['initial_alpha'], p['initial_pitch_rate'],
                                   p['initial_pitch'], 0.0],
        'lti': lambda: list(p['initial_state']) or [0.0] * len(p['state_names']),
    }[plant](), dtype=float)


def rk4(f, x, h=H):
    """Return one classical Runge-Kutta 4 step of ``x' = f(x)`` (input held)."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def preset(plant, config):
    """Return the model parameters of an installed preset over the model's defaults."""
    values = {p.name: p.default for p in MODELS[plant].parameters}
    with open(share('config', f'{config}.yaml'), encoding='utf-8') as stream:
        values.update(yaml.safe_load(stream)[plant]['ros__parameters'])
    return values


def close(a, b, rel=1e-9):
    """Return whether two vectors agree to ``rel`` of their size (and 1e-15 absolutely)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(np.abs(a - b) <= rel * np.maximum(np.abs(a), np.abs(b)) + 1e-15))


#: config, plant, the stepped input and its value (root; /cell1 gets 0.6 of it),
#: a valid model parameter change, the invalid changes (all to be refused).
PRESETS = [
    ('tank_example_1_2', 'tank', 'inflow', 2.359737e-3, ('resistance', 645.8345),
     [('area', -1.0), ('integrator', 'foo'), ('area', 'abc'), ('area', math.nan)]),
    ('tank_lab', 'tank', 'inflow', 5e-4, ('resistance', 200.0),
     [('area', -1.0), ('integrator', 'foo'), ('resistance', 'abc'), ('area', math.nan)]),
    ('tank_sqrt_lab', 'tank', 'inflow', 5e-4, ('discharge_coefficient', 3e-3),
     [('area', -0.5), ('integrator', 'foo'), ('area', 'abc'),
      ('discharge_coefficient', math.nan)]),
    ('two_tank_example_2_9', 'two_tank', 'inflow1', 2.359737e-3, ('area1', 0.4645152),
     [('area1', -1.0), ('integrator', 'foo'), ('area2', 'abc'), ('resistance12', math.nan)]),
    ('two_tank_lab', 'two_tank', 'inflow1', 5e-4, ('area1', 0.005),
     [('area2', -1.0), ('integrator', 'foo'), ('area1', 'abc'), ('area1', math.nan)]),
    ('table_example_2_2', 'table', 'force', 53.37866, ('mass', 36.25814),
     [('mass', -1.0), ('integrator', 'foo'), ('stiffness', 'abc'), ('damping', math.nan)]),
    ('aircraft_pitch', 'aircraft_pitch', 'elevator_cmd', 0.1,
     ('airframe_b', [0.464, 0.0406, 0.0]),
     [('actuator_time_constant', -0.05), ('integrator', 'foo'),
      ('actuator_time_constant', 'abc'), ('airframe_b', [math.nan, 0.0, 0.0])]),
    ('lti_first_order', 'lti', 'u', 1.0, ('a', [-4.0]),
     [('a', [1.0, 2.0]), ('integrator', 'foo'), ('a', 'abc'), ('a', [math.nan])]),
]


def test_presets_cover_the_installed_configs():
    """Every installed plant preset (not a scenario) is in PRESETS, and no other."""
    installed_presets = {p.stem for p in pathlib.Path(share('config')).glob('*.yaml')
                         if not p.stem.startswith('scenario_')}
    assert installed_presets == {row[0] for row in PRESETS}


# ------------------------------------------------------------------------ the user's shells

@pytest.fixture(scope='module')
def shell():
    """Yield the test's node and executor (rclpy initialised for this module)."""
    rclpy.init()
    node = Node('acceptance_user')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    yield Shell(node, executor)
    executor.shutdown(timeout_sec=0.0)
    node.destroy_node()
    rclpy.shutdown()


class Shell:
    """The test's node and executor with waiting helpers."""

    def __init__(self, node, executor):
        self.node = node
        self.executor = executor

    def spin_for(self, seconds):
        """Spin for ``seconds`` of wall time."""
        spin_for(self.executor, seconds, step=0.005)

    def spin_until(self, condition, timeout=20.0, what='condition'):
        """Spin until ``condition()`` holds; fail after ``timeout`` s."""
        spin_until(self.executor, condition, timeout, what, step=0.005)

    def call(self, senders, what, timeout=40.0):
        """
        Send repeatable requests at once (``send() -> future`` each); return the answers.

        A request unanswered after ``RESEND_PERIOD`` is sent again (a reply can be lost
        while discovery is incomplete: ``dynsim_ros.nodes.service_calls``).
        """
        futures = [[send()] for send in senders]
        deadline = time.monotonic() + timeout
        while True:
            resend_at = time.monotonic() + RESEND_PERIOD
            self.spin_until(lambda: all(any(f.done() for f in sent) for sent in futures)
                            or time.monotonic() > min(resend_at, deadline),
                            timeout=timeout, what=what)
            if all(any(f.done() for f in sent) for sent in futures):
                return [next(f for f in sent if f.done()).result() for sent in futures]
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            for send, sent in zip(senders, futures):
                if not any(f.done() for f in sent):
                    sent.append(send())


class Instance:
    """One plant executable under test, and a node of the test's for its topics and services."""

    _count = 0

    def __init__(self, shell, plant, config, ns, extra=()):
        self.shell, self.plant = shell, plant
        self.prefix = '' if ns == '/' else ns
        self.fqn = f'{self.prefix}/{plant}'
        args = [installed(f'{plant}_plant'), '--ros-args', '--params-file',
                share('config', f'{config}.yaml'), *extra]
        if self.prefix:
            args += ['-r', f'__ns:={ns}']
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        self.params = preset(plant, config)
        model = MODELS[plant](**self.params)
        self.states_names = list(model.state_names)
        self.inputs = list(model.input_names)
        self.topics = list(dict.fromkeys(self.states_names + list(model.output_names)))
        self.states, self.diagnostics, self.values = [], [], {n: [] for n in self.topics}
        Instance._count += 1
        self.node = node = Node(f'acceptance_user_{Instance._count}')
        shell.executor.add_node(node)
        self.subs = [node.create_subscription(JointState, f'{self.prefix}/state',
                                              self.states.append, 1000)]
        self.subs += [node.create_subscription(
            Float64, f'{self.prefix}/{name}', lambda m, n=name: self.values[n].append(m.data),
            1000) for name in self.topics]
        self.pubs = {name: node.create_publisher(Float64, f'{self.prefix}/{name}', 10)
                     for name in self.inputs}
        self.reset_client = node.create_client(Trigger, f'{self.prefix}/reset')
        self.pause_client = node.create_client(SetBool, f'{self.prefix}/pause')
        self.param_client = AsyncParameterClient(node, self.fqn)

    def on_diagnostics(self, msg, arrival):
        """Keep this plant's diagnostics statuses with a time for each (``arrival``, s)."""
        for status in msg.status:
            if status.name == f'{self.fqn}: plant':
                self.diagnostics.append((arrival, status))

    def connected(self):
        """Return whether topics and services are matched and every topic has delivered."""
        if self.proc.poll() is not None:
            raise AssertionError(f'{self.fqn} ended: {self.stop()[1]}')
        return (all(p.get_subscription_count() > 0 for p in self.pubs.values())
                and self.states and all(self.values.values())
                and self.reset_client.service_is_ready() and self.pause_client.service_is_ready()
                and self.param_client.services_are_ready())

    def publish(self, name, value):
        """Publish one input sample (``ros2 topic pub --once``)."""
        self.pubs[name].publish(Float64(data=float(value)))

    def stop(self, sig=signal.SIGINT):
        """Send ``sig``; return ``(returncode, stderr)``."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            _, err = self.proc.communicate(timeout=15.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
            raise AssertionError(f'{self.fqn} did not stop on {sig!r}: {err}')
        return self.proc.returncode, err

    def close(self):
        """Kill the process if it still runs; destroy the test's node."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()
        self.shell.executor.remove_node(self.node)
        self.node.destroy_node()


def segments(states):
    """Split states into runs of consecutive frames (stamps exactly one step apart)."""
    runs = [[states[0]]]
    for prev, msg in zip(states, states[1:]):
        if stamp_ns(msg.header.stamp) - stamp_ns(prev.header.stamp) == H_NS:
            runs[-1].append(msg)
        else:
            runs.append([msg])
    return runs


def simulate(plant, config, name, value, step_frame, frames, path):
    """Start ``simulate`` for the step of input ``name`` at frame ``step_frame``."""
    return subprocess.Popen(
        [installed('simulate'), plant, '--params-file', share('config', f'{config}.yaml'),
         '--integrator', 'rk4', '--step-size', repr(H), '--input-policy', 'hold',
         '--duration', repr(frames * H),
         '--input', f'{name}=step:0,{value!r},{(step_frame - 0.5) * H!r}', '--csv', str(path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def read_csv(path):
    """Return the CSV of ``simulate`` as ``{column: array}``."""
    with open(path, encoding='utf-8') as stream:
        rows = list(csv.reader(stream))
    table = np.array(rows[1:], dtype=float)
    return {name: table[:, i] for i, name in enumerate(rows[0])}


def _input_vector(inst, values):
    """Return the input vector (inputs not given are 0)."""
    return np.array([values.get(name, 0.0) for name in inst.inputs])


class Case:
    """One preset of PRESETS under test: its two instances (root and /cell1), what they get."""

    def __init__(self, shell, index):
        (self.config, self.plant, self.name, value, self.change,
         self.invalid) = PRESETS[index]
        self.root = Instance(shell, self.plant, self.config, '/', CATCH_UP)
        self.cell = Instance(shell, self.plant, self.config, '/cell1', CATCH_UP)
        self.pair = (self.root, self.cell)
        self.steps = {self.root: 0.6 * value, self.cell: value}
        # SIGINT and SIGTERM, root and /cell1 swapping them from one preset to the next.
        sigs = [signal.SIGINT, signal.SIGTERM]
        self.signals = dict(zip(self.pair, sigs if index % 2 == 0 else sigs[::-1]))
        low = MODELS[self.plant](**self.root.params).input_range(self.name)[0]
        self.bad = [math.nan, math.inf] + ([low - 1e-3] if math.isfinite(low) else [])


def _all_succeed(shell, senders, what):
    """Wait for service calls; assert every response is a success."""
    for response in shell.call(senders, what):
        assert response.success, (what, response.message)


@pytest.mark.parametrize('index', range(len(PRESETS)), ids=[row[0] for row in PRESETS])
def test_preset_in_real_time_root_and_namespace(shell, tmp_path, index):
    """
    Drive, watch, retune, break, pause, reset and stop a preset's two instances.

    Only one instance runs in the root namespace at a time: two plants there
    would share ``/state``, ``/reset`` and ``/pause``.
    """
    insts, runs, sim_errors = [], {}, {}
    # The plants' diagnostics stamps (their system clock at publishing), not when the
    # busy test executor got to them, time the diagnostics period.
    diag_sub = shell.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: [i.on_diagnostics(m, stamp_ns(m.header.stamp) * 1e-9) for i in insts], 10)
    try:
        case = Case(shell, index)
        insts.extend(case.pair)
        shell.spin_until(lambda: all(i.connected() for i in insts), what='the plants to come up')
        _all_succeed(shell, [lambda i=i: i.reset_client.call_async(Trigger.Request())
                             for i in insts], 'reset')
        shell.spin_for(0.1)
        for inst in insts:
            inst.publish(case.name, case.steps[inst])
        # Wait for the step in the frames, and five more frames after it.
        shell.spin_until(lambda: all(_frames_after_step(i, case) >= 5 for i in insts),
                         what='frames with the step')
        for inst in insts:
            for sample in case.bad:
                inst.publish(case.name, sample)
        shell.spin_for(0.15)
        # ros2 param set: a valid model parameter.
        pname, pvalue = case.change
        senders = [lambda i=i: i.param_client.set_parameters([Parameter(pname, value=pvalue)])
                   for i in insts]
        for result in shell.call(senders, 'set_parameters'):
            assert result.results[0].successful, result.results[0].reason
        shell.spin_until(lambda: all(_frames_after_change(i, case) >= 6 for i in insts),
                         what='frames with the change')
        # Invalid ones: refused with a reason naming parameter, value and what is allowed.
        for pname, pvalue in case.invalid:
            senders = [lambda i=i, n=pname, v=pvalue:
                       i.param_client.set_parameters([Parameter(n, value=v)]) for i in insts]
            for result in shell.call(senders, 'set_parameters'):
                outcome = result.results[0]
                assert not outcome.successful, (pname, pvalue)
                for word in (f"'{pname}'", repr(pvalue), 'allowed'):
                    assert word in outcome.reason, (word, outcome.reason)
        # ... and the values in force are the valid ones (ros2 param get).
        names = sorted({pname for pname, _ in case.invalid})
        for inst in insts:
            got = shell.call([lambda: inst.param_client.get_parameters(names)], 'get')[0]
            current = {**inst.params, case.change[0]: case.change[1], 'integrator': 'rk4'}
            for pname, pvalue in zip(names, got.values):
                kept, expected = parameter_value_to_python(pvalue), current[pname]
                if isinstance(expected, (list, tuple)):
                    kept, expected = list(kept), list(expected)
                assert kept == expected, (inst.fqn, pname, kept)
        # ros2 service call pause true / false.
        _all_succeed(shell, [lambda i=i: i.pause_client.call_async(SetBool.Request(data=True))
                             for i in insts], 'pause')
        _drain(shell, insts)
        counts = {i: (len(i.states), {n: len(v) for n, v in i.values.items()}) for i in insts}
        paused_at = time.time()
        # The frames of the step and of the change are known now: simulate meanwhile.
        frames = {}
        for inst in insts:
            k, j = frames[inst] = locate(inst, case.name, case.steps[inst])
            assert k is not None and j is not None, (inst.fqn, k, j)
            assert k >= 1, f'{inst.fqn}: the step landed before the reset frame'
            assert j >= k + 5, f'{inst.fqn}: the step (frame {k}) and the change ({j})'
            path = tmp_path / f'{case.config}{inst.prefix.replace("/", "_")}.csv'
            runs[inst] = (path, simulate(case.plant, case.config, case.name,
                                         case.steps[inst], k, j, path))
        shell.spin_for(0.3)
        for inst in insts:
            assert len(inst.states) == counts[inst][0], f'{inst.fqn} published while paused'
        # resumed_at and reset_at are when the requests went out: the plant acts on them
        # at once, however late the busy test executor gets to the responses.
        resumed_at = time.time()
        _all_succeed(shell, [lambda i=i: i.pause_client.call_async(SetBool.Request(data=False))
                             for i in insts], 'resume')
        shell.spin_until(lambda: all(len(segments(i.states)) >= 3
                                     and len(segments(i.states)[2]) >= 20 for i in insts),
                         what='frames after the resume')
        reset_at = time.time()
        _all_succeed(shell, [lambda i=i: i.reset_client.call_async(Trigger.Request())
                             for i in insts], 'reset')
        shell.spin_until(lambda: all(len(segments(i.states)) >= 4 for i in insts),
                         what='frames after the reset')
        # Diagnostics at about 1 Hz, with the rejected samples counted.
        key, count = f'input_rejected.{case.name}', str(len(case.bad))
        shell.spin_until(lambda: all(
            len(i.diagnostics) >= 2
            and any({kv.key: kv.value for kv in s.values}.get(key) == count
                    for _, s in i.diagnostics) for i in insts), what='diagnostics')
        shell.spin_for(0.1)
        for inst in insts:
            code, err = inst.stop(case.signals[inst])
            assert code == 0, err
            assert 'Traceback' not in err and 'Exception' not in err, err
    finally:
        shell.node.destroy_subscription(diag_sub)
        for inst in insts:
            inst.close()
        for inst, (_, proc) in runs.items():
            sim_errors[inst] = proc.communicate(timeout=60)[1]

    for inst in insts:
        k, j = frames[inst]
        job = check_run(inst, case.name, case.steps[inst], case.change, k, j, paused_at,
                        resumed_at, reset_at)
        path, proc = runs[inst]
        assert proc.returncode == 0, sim_errors[inst]
        check_against_simulate(inst, job, j, read_csv(path), counts[inst])
        check_diagnostics(inst, case.name, len(case.bad))


def _frames_after_step(inst, case):
    """Return how many frames after the reset followed the step's first one (-1: none yet)."""
    k, _ = locate(inst, case.name, case.steps[inst])
    if k is None:
        return -1
    return len(segments(inst.states)[1]) - 1 - k


def _frames_after_change(inst, case):
    """Return how many frames after the reset had the change (0: none yet)."""
    _, j = locate(inst, case.name, case.steps[inst])
    if j is None:
        return 0
    return len(segments(inst.states)[1]) - j


def _drain(shell, insts, quiet=0.5, timeout=10.0):
    """Spin until no instance has received a state for ``quiet`` s (the in-flight ones)."""
    deadline = time.monotonic() + timeout
    last, since = None, time.monotonic()
    while True:
        counts = [len(i.states) for i in insts]
        if counts != last:
            last, since = counts, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return
        assert time.monotonic() < deadline, 'states kept arriving after the pause'
        shell.executor.spin_once(timeout_sec=0.01)


def locate(inst, name, step):
    """
    Return ``(k, j)``: the first frames after the reset with the step, and with the change.

    The published derivatives say which input and which parameters each
    frame was computed with.  Either is None when no frame shows it yet.
    """
    f, old = DERIVATIVES[inst.plant], inst.params
    u0, u1 = _input_vector(inst, {}), _input_vector(inst, {name: step})
    runs = segments(inst.states)
    if len(runs) < 2:
        return None, None
    frames = [(np.array(m.position), np.array(m.velocity)) for m in runs[1]]
    k = next((i for i, (x, v) in enumerate(frames) if not close(v, f(old, x, u0))), None)
    if k is None:
        return None, None
    j = next((i for i in range(k, len(frames))
              if not close(frames[i][1], f(old, frames[i][0], u1))), None)
    return k, j


def check_run(inst, name, step, change, k, j, paused_at, resumed_at, reset_at):
    """
    Check one instance's published states against the plant equations written out here.

    Returns
    -------
    dict
        ``first`` (index of the reset frame among all states received) and
        ``run`` (the frames from the reset to the pause).

    """
    f = DERIVATIVES[inst.plant]
    old = inst.params
    new = {**old, change[0]: change[1]}
    x0 = initial_state(inst.plant, old)
    u0, u1 = _input_vector(inst, {}), _input_vector(inst, {name: step})
    runs = segments(inst.states)
    # Before the reset, after it, after resume, after the second reset.
    assert len(runs) == 4, [(len(r), stamp_ns(r[0].header.stamp)) for r in runs]
    for run in runs:
        for msg in run:
            assert list(msg.name) == inst.states_names
    run = runs[1]
    pos = [np.array(m.position) for m in run]
    vel = [np.array(m.velocity) for m in run]
    assert close(pos[0], x0), (pos[0], x0)
    assert (k, j) == locate(inst, name, step)
    for i in range(k):
        assert close(vel[i], f(old, pos[i], u0)), i
    for i in range(k, j):
        assert close(vel[i], f(old, pos[i], u1)), i
    # From frame j on: the new parameter's derivative and steps, no gap.
    after = [(np.array(m.position), np.array(m.velocity)) for m in run[j:] + runs[2]]
    for i, (x, v) in enumerate(after):
        assert close(v, f(new, x, u1)), (i, v, f(new, x, u1))
        if i + 1 < len(after):
            assert close(after[i + 1][0], rk4(lambda y: f(new, y, u1), x)), i
    assert len(run) - j >= 5, 'too few frames after the change'
    assert not close(rk4(lambda y: f(new, y, u1), pos[-1]), rk4(lambda y: f(old, y, u1), pos[-1]),
                     rel=1e-6), 'the change makes no difference to the trajectory'
    # Paused: no frames; resumed: the next frame at once, stamped about then.
    first_resumed = stamp_ns(runs[2][0].header.stamp) * 1e-9
    assert abs(first_resumed - resumed_at) < 0.5
    assert first_resumed - stamp_ns(run[-1].header.stamp) * 1e-9 > 0.3
    assert stamp_ns(run[-1].header.stamp) * 1e-9 < paused_at
    # Second reset: initial state with the new parameter and the last input still in force.
    third = runs[3]
    assert close(third[0].position, x0)
    assert abs(stamp_ns(third[0].header.stamp) * 1e-9 - reset_at) < 0.5
    for a, b in zip(third, third[1:]):
        assert close(b.position, rk4(lambda y: f(new, y, u1), np.array(a.position)))
    assert close(third[0].velocity, f(new, x0, u1))
    return {'first': len(runs[0]), 'run': run}


def check_against_simulate(inst, job, j, table, counts):
    """Frames 0..j from the reset equal ``simulate``'s rows: states and Float64 topics."""
    first = job['first']
    states = np.array([list(m.position) for m in job['run'][:j + 1]])
    expected = np.column_stack([table[n] for n in inst.states_names])
    assert expected.shape == states.shape
    np.testing.assert_array_equal(states, expected)  # bit for bit: the same core
    np.testing.assert_array_equal(table['t'], np.arange(j + 1) * H)
    # The Float64 topics carry the same frames (aligned from the last one before the
    # pause); frame j is published with the new parameter, so its outputs are the new
    # model's.
    n_states, n_values = counts
    for name in inst.topics:
        offset = n_values[name] - n_states
        got = inst.values[name][first + offset:first + offset + j]
        np.testing.assert_array_equal(got, table[name][:j], err_msg=name)


def check_diagnostics(inst, name, rejected):
    """Check keys, levels, identity and the period of one instance's diagnostics."""
    kinds = ('input_age', 'input_stale', 'input_rejected', 'input_accepted', 'actuator_fault')
    keys = DIAGNOSTIC_KEYS | {f'{kind}.{n}' for kind in kinds for n in inst.inputs}
    arrivals = [a for a, _ in inst.diagnostics]
    for arrival, status in inst.diagnostics:
        values = {kv.key: kv.value for kv in status.values}
        assert set(values) == keys, set(values) ^ keys
        assert status.hardware_id == inst.plant
        assert values['plant'] == inst.plant and values['integrator'] == 'rk4'
        assert values['step_size'] == '0.01' and values['fault'] == ''
        assert values['mode'] in ('running', 'paused')
        # rk4 at 0.01 s is accurate on every preset (the aircraft's -20 1/s: 1.6e-5).
        assert 0.0 <= float(values['root_error']) < 1e-3, values['root_error']
        level = status.level[0]
        # OK when healthy; a WARN may only say that the machine was slow (it is shared).
        # No slips: the stamps are gap-free (a resume re-anchors without slipping).
        assert level == 0 or (level == 1 and 'real-time factor' in status.message), \
            status.message
        assert values['slips'] == '0' and values['clock_jumps_back'] == '0', values
    assert sum(s.level[0] == 0 for _, s in inst.diagnostics) >= 1
    gaps = np.diff(arrivals)
    assert np.all((gaps > 0.3) & (gaps < 2.5)), gaps
    last = {kv.key: kv.value for kv in inst.diagnostics[-1][1].values}
    assert last[f'input_rejected.{name}'] == str(rejected)


# ------------------------------------------------------------------------ start-up refusals

def _file(tmp_path, name, text):
    """Write a params file; return its path."""
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return str(path)


def test_bad_start_is_one_error_line_and_status_2(tmp_path):
    """Bad values, files with a wrong type or a bad value, malformed and missing files."""
    malformed = _file(tmp_path, 'malformed.yaml', 'tank:\n  ros__parameters:\n    area: [1\n')
    missing = str(tmp_path / 'missing.yaml')
    cases = [
        ('tank', ['-p', 'area:=abc'], ["'area'", "'abc'", '> 0']),
        ('two_tank', ['-p', 'area1:=-1.0'], ["'area1'", '-1.0', '> 0']),
        ('table', ['-p', 'integrator:=foo'], ["'integrator'", "'foo'", "'rk4'"]),
        ('aircraft_pitch', ['-p', 'elevator_limit:=2.0'],
         ["'elevator_limit'", '2.0', '<= 1.5708']),
        ('lti', ['-p', 'a:=[1.0, 2.0]'], ["'a'", '[1.0, 2.0]', 'length 1']),
        ('tank', ['--params-file', malformed], ['malformed.yaml', 'not valid YAML', 'line 4']),
        ('two_tank', ['--params-file', missing], ['missing.yaml', 'cannot be read',
                                                  'No such file']),
        ('tank', ['--params-file', _file(tmp_path, 'negative.yaml',
                                         'tank:\n  ros__parameters:\n    area: -1.0\n'),
                  '-r', '__ns:=/cell1'], ["'area'", '-1.0', '> 0']),
    ]
    wrong = {'tank': 'resistance', 'table': 'damping', 'lti': 'initial_state'}
    for i, (plant, pname) in enumerate(wrong.items()):
        path = _file(tmp_path, f'{plant}_wrong_type.yaml',
                     f"{plant}:\n  ros__parameters:\n    {pname}: 'big'\n")
        cases.append((plant, ['--params-file', path] + (['-r', '__ns:=/cell1'] if i % 2 else []),
                      [f"'{pname}'", "'big'", 'not allowed']))
    # Arguments rcl itself refuses in rclpy.init: it logs a line of its own first.
    mixed = _file(tmp_path, 'mixed.yaml', "table:\n  ros__parameters:\n    mass: [1.0, 'a']\n")
    cases = [(plant, args, words, False) for plant, args, words in cases] + [
        ('lti', ['-p', 'a'], ['invalid ROS arguments', "'-p a'"], True),
        ('table', ['--params-file', mixed], ['invalid ROS arguments', 'mixed.yaml'], True)]
    for batch in range(0, len(cases), 7):
        procs = [(subprocess.Popen([installed(f'{plant}_plant'), '--ros-args', *args],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
                  plant, args, words, by_rcl)
                 for plant, args, words, by_rcl in cases[batch:batch + 7]]
        for proc, plant, args, words, by_rcl in procs:
            _, err = proc.communicate(timeout=60)
            assert proc.returncode == 2, (args, err)
            assert 'Traceback' not in err, err
            lines = [line for line in err.splitlines() if line.strip()]
            if by_rcl:
                assert len(lines) == 2 and '[rcl]: Failed to parse' in lines[0], (args, err)
            else:
                assert len(lines) == 1, (args, err)
            assert lines[-1].startswith(f'{plant}_plant: error: '), lines[-1]
            for word in words:
                assert word in lines[-1], (word, lines[-1])


# ----------------------------------------------------------------------------- sim time

#: One preset per plant and a constant input that makes it move.
SIM_TIME = [('tank_sqrt_lab', 'tank', {'inflow': 2e-4}),
            ('two_tank_lab', 'two_tank', {'inflow1': 1e-3, 'inflow2': 2e-4}),
            ('table_example_2_2', 'table', {'force': 53.37866, 'disturbance': -3.0}),
            ('aircraft_pitch', 'aircraft_pitch', {'elevator_cmd': -0.05}),
            ('lti_first_order', 'lti', {'u': 3.0})]


def _status_values(inst):
    """Return the key-values of the latest status of ``inst``."""
    return {kv.key: kv.value for kv in inst.diagnostics[-1][1].values}


def test_use_sim_time_runs_exactly_the_frames_the_clock_advances(shell):
    """Every plant under a test /clock: nothing before it, k frames per k steps, none still."""
    t0 = 1_000_000_000
    insts = [Instance(shell, plant, config, f'/sim_{plant}', ['-p', 'use_sim_time:=true'])
             for config, plant, _ in SIM_TIME]
    inputs = {inst: values for inst, (_, _, values) in zip(insts, SIM_TIME)}
    clock = shell.node.create_publisher(Clock, '/clock', 10)
    diag_sub = shell.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: [i.on_diagnostics(m, time.monotonic()) for i in insts], 10)

    def ready():
        """Return whether everything is matched; keep publishing the inputs meanwhile."""
        for inst in insts:
            if inst.proc.poll() is not None:
                raise AssertionError(f'{inst.fqn} ended: {inst.stop()[1]}')
            for name, value in inputs[inst].items():
                inst.publish(name, value)
        return (clock.get_subscription_count() >= len(insts) and all(
            all(p.get_subscription_count() > 0 for p in i.pubs.values())
            and all(s.get_publisher_count() > 0 for s in i.subs) and i.diagnostics
            for i in insts))

    def tick(ns):
        """Publish /clock = ``ns``."""
        clock.publish(Clock(clock=Time(nanoseconds=ns).to_msg()))

    def advance(n):
        """Move the clock to frame ``n``; wait for every plant's frames up to it."""
        expected[:] = [t0 + k * H_NS for k in range(n + 1)]
        deadline = time.monotonic() + 20.0
        while not all(len(i.states) >= len(expected) for i in insts):
            assert time.monotonic() < deadline, f'timed out waiting for frames up to {n}'
            tick(t0 + n * H_NS)  # again: the plants' /clock subscriptions are best effort
            shell.spin_for(0.1)

    expected = []
    try:
        shell.spin_until(ready, what='the plants and their first diagnostics')

        def accepted():
            """Return whether each plant's status shows every input taken."""
            # Before any tick: a loaded plant could read the first tick before its inputs.
            ready()
            return all(all(int(float(_status_values(i).get(f'input_accepted.{name}', 0))) > 0
                           for name in inputs[i]) for i in insts)
        shell.spin_until(accepted, what="every plant's status showing its inputs taken")
        for inst in insts:
            assert not inst.states, f'{inst.fqn} ran without a clock'
            values = {kv.key: kv.value for kv in inst.diagnostics[-1][1].values}
            assert values['mode'] == 'waiting for clock'
        for n in list(range(6)) + [25]:
            advance(n)
        tick(t0 + 25 * H_NS + H_NS // 2)  # half a frame: nothing due
        shell.spin_for(0.5)
        for inst in insts:
            assert [stamp_ns(m.header.stamp) for m in inst.states] == expected, inst.fqn
            f, p = DERIVATIVES[inst.plant], inst.params
            u = _input_vector(inst, inputs[inst])
            x = initial_state(inst.plant, p)
            for msg in inst.states:
                assert close(msg.position, x), (inst.fqn, msg.position, x)
                assert close(msg.velocity, f(p, x, u)), inst.fqn
                x = rk4(lambda y: f(p, y, u), x)
            assert not close(inst.states[-1].position, inst.states[0].position)
        for inst in insts:
            code, err = inst.stop(signal.SIGINT)
            assert code == 0 and 'Traceback' not in err, err
    finally:
        shell.node.destroy_subscription(diag_sub)
        shell.node.destroy_publisher(clock)
        for inst in insts:
            inst.close()
