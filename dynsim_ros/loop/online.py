"""
The closed loop of a scenario in real time, over ROS 2 topics between processes.

:func:`run` starts the scenario's installed node executables
(``lib/dynsim_ros/<exe>`` under the package prefix) with
``--ros-args -r __ns:=/<scenario> --params-file <config> [--params-file
<extra> ...] -r <remaps>``, records the loop as any monitor would (an
in-process rclpy node, ``loop_monitor`` in the scenario's namespace,
subscribed to ``setpoint``, ``measurement``, ``command``, the controlled
output, the disturbance, the plant's ``state`` and ``/diagnostics``), then
stops the nodes with SIGINT and checks that each exits with status 0.
The nodes' output goes to log files in a temporary directory, removed after
a healthy run and named in the problems (or the error) otherwise.

Start order and timing
    The nodes start one by one: plant, sensor, controller, then (for a
    disturbance scenario) the signal node.  After each start the runner
    waits until the node's publishers and subscriptions are in the ROS
    graph and its first message reached the monitor (the plant's state, a
    measurement, a command and setpoint, a disturbance sample), so the
    loop is connected before the node that makes the step starts its
    profile clock (the step is at the profile's time after that node
    started).  The judged window starts at the step, the arrival of the
    first setpoint (disturbance) message at its final value, and lasts the
    scenario's duration.  A node that exits early (a bad parameter) ends
    the run with its error line.

Times
    Every time is the host's system clock in seconds from the monitor's
    start: the plant output at its frame stamps (``state.header.stamp``,
    the frame's due time on the plant's clock, the system clock), the
    other signals at their arrival at the monitor (DDS reception stamps).

Latency (all measured at the monitor, so they include the receivers'
sampling phase, which is what a loop experiences):

- *plant frame -> measurement*: for each measurement, its arrival minus
  the stamp of the latest plant frame at or before it; the age of the
  newest plant output the sensor could have sampled, plus the sensor's
  publish and delivery time.
- *measurement -> command*: from each measurement's arrival to the next
  command's arrival: the controller's wait for its tick plus its compute
  and delivery time.
- *command -> plant frame*: from each command's arrival to the stamp of the
  first plant frame due at or after it, the frame that samples it (the
  plant uses, for frame ``n``, the latest sample that arrived by the frame's
  due time; its effect appears in the state stamped one step later).  The
  arrival at the monitor stands for the arrival at the plant: both are
  subscribers of the same message on the same host.
- *measurement -> plant frame*: both of the last two chained, the loop's
  transport delay from a measurement to the first frame that uses the
  command computed from it.

The offline ``sample`` transport model bounds the first by one plant frame
and the last by one controller period plus one frame; the report counts
the samples beyond those bounds (plus ``LATENCY_SLACK`` for delivery),
which happen when a node's timer fires late on a busy machine.

Health
    From the plant's last diagnostics (after the window): frames run, late
    wake-ups, catch-up frames, slips, lateness and compute time, and the
    lowest real-time factor of the plant's windows during the run; the
    counters are split at the step by the plant's last diagnostics before
    it.  From the frame stamps: missing frames and the real-time factor of
    the stamps against their arrival.  A run is healthy when every node
    started and exited with status 0, the plant did not slip after the step
    (a slip before it, while the loop is at rest and nothing is judged, for
    instance while the other nodes start on a busy machine, is reported
    only), did not fault or leave running,
    the plant was receiving commands (and the disturbance) when the step
    came, the controller never had a stale measurement, and the window
    could be judged.
"""

from dataclasses import dataclass, field
import math
import os
import pathlib
import shutil
import signal
import subprocess
import tempfile
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from dynsim_ros.loop.traces import Series, Trace
from dynsim_ros.models import MODELS
from dynsim_ros.settings.plant import DEFAULTS as PLANT_DEFAULTS
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

#: Longest wait for one node to start and connect [s].
START_TIMEOUT = 30.0
#: Longest wait for a node to exit after SIGINT [s].
STOP_TIMEOUT = 10.0
#: Extra wait for the step beyond its profile time [s].
STEP_MARGIN = 20.0
#: Diagnostic period assumed when the plant block does not set one [s].
DIAGNOSTICS_PERIOD = PLANT_DEFAULTS['diagnostics_period']
#: Latency allowed beyond the sample times before a hop exceeds the offline model [s].
LATENCY_SLACK = 0.003


class OnlineError(RuntimeError):
    """The online run could not be done (a node failed, no step); the message says why."""


@dataclass
class Health:
    """
    The real-time health of an online run (see the module docstring).

    Attributes
    ----------
    plant : dict
        The plant's last diagnostics values by key (text as published).
    rtf_min : float or None
        Lowest plant real-time factor reported during the run.
    rtf_stamps : float or None
        Frame-stamp span over arrival span of the state messages in the window.
    frames_received, frames_missing : int
        State messages in the window, and frames whose message did not arrive.
    window, before_step : dict
        The plant's ``slips``, ``slipped_frames``, ``late_callbacks`` and
        ``catch_up_frames`` from the step to the end, and before the step (from
        its last diagnostics before the step).
    latency : dict
        Lists of seconds: ``plant_sensor``, ``sensor_command``,
        ``command_plant``, ``loop``.
    beyond_model, latency_samples : int
        How many of the ``plant_sensor`` and ``loop`` samples exceed the
        offline ``sample`` transport model (one plant frame, and one
        controller period plus one frame, each plus ``LATENCY_SLACK``), of
        how many.
    exit_codes : dict
        Exit status of each node after SIGINT (None if it had to be killed).
    problems : list of str
        Everything that makes the run unhealthy.

    """

    plant: dict = field(default_factory=dict)
    rtf_min: float = None
    rtf_stamps: float = None
    frames_received: int = 0
    frames_missing: int = 0
    window: dict = field(default_factory=dict)
    before_step: dict = field(default_factory=dict)
    beyond_model: int = 0
    latency_samples: int = 0
    latency: dict = field(default_factory=dict)
    exit_codes: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)

    @property
    def healthy(self):
        """Return whether nothing went wrong."""
        return not self.problems


def executable(name):
    """
    Return the path of an installed console script of the package.

    Raises
    ------
    OnlineError
        When the package or the script is not installed.

    """
    try:
        from ament_index_python.packages import get_package_prefix
        prefix = get_package_prefix('dynsim_ros')
    except (ImportError, LookupError, ValueError) as err:
        raise OnlineError(f'dynsim_ros is not installed in the ament index ({err}); build it '
                          'with scripts/setup.sh and source scripts/env.sh') from None
    path = pathlib.Path(prefix) / 'lib' / 'dynsim_ros' / name
    if not path.exists():
        raise OnlineError(f'{path} is missing: rebuild with scripts/setup.sh')
    return str(path)


def command_line(scenario, launch):
    """Return the argv that starts one node of the scenario."""
    argv = [executable(launch.executable), '--ros-args', '-r', f'__ns:={scenario.namespace}']
    for path in scenario.files:
        argv += ['--params-file', str(path)]
    for source, target in launch.remaps:
        argv += ['-r', f'{source}:={target}']
    return argv


class NodeProcess:
    """
    One node executable run as a child process, its output in a log file.

    Parameters
    ----------
    launch : dynsim_ros.loop.scenario.NodeLaunch
        What to start.
    argv : list of str
        Its command line.
    logdir : pathlib.Path
        Where its log (stdout and stderr) goes.

    """

    def __init__(self, launch, argv, logdir):
        self.launch = launch
        self.argv = argv
        self.log_path = pathlib.Path(logdir) / f'{launch.name}.log'
        env = dict(os.environ, PYTHONUNBUFFERED='1')
        with open(self.log_path, 'wb') as log:
            self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log,
                                         stderr=subprocess.STDOUT, env=env)
        self.exit_code = None

    @property
    def name(self):
        """Return the node name."""
        return self.launch.name

    def exited(self):
        """Return the exit status if the process has ended, else None."""
        return self.proc.poll()

    def error_line(self):
        """Return the most telling line of the node's output (an ``error:`` line if any)."""
        try:
            lines = [ln.strip() for ln in self.log_path.read_text(errors='replace').splitlines()
                     if ln.strip()]
        except OSError:
            return '(no output)'
        for line in reversed(lines):
            if 'error' in line.lower():
                return line
        return lines[-1] if lines else '(no output)'

    def stop(self, timeout=STOP_TIMEOUT):
        """Send SIGINT, wait for the exit and return the status (None when killed)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                self.exit_code = None
                return None
        self.exit_code = self.proc.returncode
        return self.exit_code


class Monitor(Node):
    """
    The recorder: subscribes to the loop's topics and keeps every sample.

    Each record is ``(arrival [s], value)``; the plant's state records are
    ``(stamp [s], value of the controlled output, arrival [s])``.  Times are
    seconds since ``origin`` (system clock, ns).
    """

    def __init__(self, scenario, context, origin):
        super().__init__('loop_monitor', namespace=scenario.namespace, context=context)
        self.origin = origin
        self.scenario = scenario
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.records = {'setpoint': [], 'measurement': [], 'command': [], 'output': [],
                        'disturbance': [], 'state': [], 'diagnostics': [], 'controller': []}
        topics = {'setpoint': 'setpoint', 'measurement': 'measurement', 'command': 'command',
                  'output': scenario.controlled_output}
        if scenario.disturbance_input:
            topics['disturbance'] = scenario.disturbance_input
        for key, topic in topics.items():
            self.create_subscription(
                Float64, topic, lambda msg, info, key=key: self._on_value(key, msg, info), qos)
        self.create_subscription(JointState, 'state', self._on_state, qos)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, qos)
        self._plant_status = f'{scenario.fqn(scenario.plant)}: plant'
        self._controller_status = f"{scenario.fqn('controller')}: controller"
        self._state_index = None

    def _arrival(self, info):
        """Return a message's reception time [s since origin]."""
        stamp = info.get('received_timestamp') if isinstance(info, dict) else None
        if not stamp:
            stamp = time.time_ns()
        return (stamp - self.origin) * 1e-9

    def now(self):
        """Return the current time [s since origin]."""
        return (time.time_ns() - self.origin) * 1e-9

    def _on_value(self, key, msg, info):
        """Keep one Float64 sample."""
        self.records[key].append((self._arrival(info), float(msg.data)))

    def _on_state(self, msg, info):
        """Keep the controlled output from the plant's stamped state."""
        if self._state_index is None:
            names = list(msg.name)
            if self.scenario.controlled_output not in names:
                self._state_index = -1
            else:
                self._state_index = names.index(self.scenario.controlled_output)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        value = (float(msg.position[self._state_index]) if self._state_index >= 0
                 else math.nan)
        self.records['state'].append(((stamp - self.origin) * 1e-9, value, self._arrival(info)))

    def _on_diagnostics(self, msg, info):
        """Keep the plant's and the controller's statuses."""
        for status in msg.status:
            if status.name == self._plant_status:
                key = 'diagnostics'
            elif status.name == self._controller_status:
                key = 'controller'
            else:
                continue
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            values = {kv.key: kv.value for kv in status.values}
            self.records[key].append((self._arrival(info), level, status.message, values))

    def has(self, kind, topic, node_name):
        """Return whether the graph shows ``node_name`` of the scenario on ``topic``."""
        full = topic if topic.startswith('/') else f'{self.scenario.namespace}/{topic}'
        infos = (self.get_publishers_info_by_topic(full) if kind == 'pub'
                 else self.get_subscriptions_info_by_topic(full))
        return any(i.node_name == node_name and i.node_namespace == self.scenario.namespace
                   for i in infos)


def _ready(monitor, scenario, launch):
    """Return what a just-started node still lacks ('' when it is connected)."""
    rec = monitor.records
    output = scenario.controlled_output
    checks = {
        'plant': [('pub', 'state'), ('pub', output), ('sub', 'command')]
        + ([('sub', scenario.disturbance_input)] if scenario.disturbance_input else []),
        'sensor': [('sub', output), ('pub', 'measurement')],
        'controller': [('sub', 'measurement'), ('pub', 'command')],
        'signal': [('pub', scenario.disturbance_input)],
    }[launch.role]
    for kind, topic in checks:
        if not monitor.has(kind, topic, launch.name):
            return f"its {'publisher' if kind == 'pub' else 'subscription'} on '{topic}'"
    first = {'plant': ['state'], 'sensor': ['measurement'],
             'controller': ['command', 'setpoint'], 'signal': ['disturbance']}[launch.role]
    for key in first:
        if not rec[key]:
            return f"its first '{key}' message"
    return ''


def _diag_value(values, key):
    """Return a diagnostics value as a float, or None (``n/a``, missing, not a number)."""
    try:
        value = float(values.get(key, 'n/a'))
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


class _Run:
    """The state of one online run (processes, monitor, executor thread)."""

    def __init__(self, scenario, log):
        self.scenario = scenario
        self.log = log
        self.processes = []
        self.origin = time.time_ns()
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.monitor = Monitor(scenario, self.context, self.origin)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.monitor)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        self.logdir = pathlib.Path(tempfile.mkdtemp(prefix=f'dynsim_loop_{scenario.name}_'))

    def _spin(self):
        """Spin the monitor until shutdown."""
        try:
            self.executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def check_processes(self):
        """Raise OnlineError when a started node has exited."""
        for proc in self.processes:
            status = proc.exited()
            if status is not None:
                raise OnlineError(
                    f'node {proc.name} ({proc.launch.executable}) exited with status {status} '
                    f'before the run ended: {proc.error_line()} (log: {proc.log_path})')

    def wait(self, condition, timeout, what):
        """Wait until ``condition()`` is true, watching the nodes; raise on timeout."""
        deadline = time.monotonic() + timeout
        while True:
            self.check_processes()
            if condition():
                return
            if time.monotonic() > deadline:
                raise OnlineError(f'timed out after {timeout:g} s waiting for {what}')
            time.sleep(0.02)

    def start(self, launch):
        """Start one node and wait until it is connected."""
        argv = command_line(self.scenario, launch)
        self.processes.append(NodeProcess(launch, argv, self.logdir))
        lacking = ['']

        def connected():
            """Return whether the node is in the graph and has been heard."""
            lacking[0] = _ready(self.monitor, self.scenario, launch)
            return not lacking[0]
        try:
            self.wait(connected, START_TIMEOUT, f'node {launch.name}')
        except OnlineError as err:
            if 'timed out' in str(err):
                raise OnlineError(f'node {launch.name} did not connect within '
                                  f'{START_TIMEOUT:g} s (still missing {lacking[0]}); log: '
                                  f'{self.processes[-1].log_path}') from None
            raise

    def plant_received(self, input_name, before=None):
        """Return whether a plant diagnostics (arrived by ``before``) shows ``input_name`` fed."""
        for arrival, _, _, values in list(self.monitor.records['diagnostics']):
            if before is not None and arrival > before:
                break
            if _diag_value(values, f'input_age.{input_name}') is not None:
                return True
        return False

    def stop(self):
        """Stop every node (last started first) and the monitor; return exit codes."""
        codes = {}
        for proc in reversed(self.processes):
            codes[proc.name] = proc.stop()
        try:
            self.executor.shutdown(timeout_sec=2.0)
        finally:
            self.monitor.destroy_node()
            rclpy.try_shutdown(context=self.context)
            self.thread.join(timeout=2.0)
        return codes


def run(scenario, log=None):
    """
    Run the scenario in real time; return ``(trace, health)``.

    Records the scenario's ``duration`` after the step (load the scenario
    with another ``duration`` to shorten or lengthen a run).

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The loaded scenario.
    log : callable, optional
        ``log(text)`` gets progress lines (default: none).

    Raises
    ------
    OnlineError
        When a node fails to start or exits early, does not connect, or the
        step is not observed; the message says which node and why.

    """
    log = log or (lambda text: None)
    duration = scenario.duration
    step = scenario.step
    h = scenario.step_size
    period = float(scenario.plant_setting('diagnostics_period') or DIAGNOSTICS_PERIOD)
    state = _Run(scenario, log)
    codes = {}
    problems = []
    try:
        for launch in scenario.nodes():
            if launch.role == 'signal':
                # The controller closes the loop before the disturbance clock starts.
                state.wait(lambda: state.plant_received(scenario.command_input),
                           START_TIMEOUT, 'the plant to receive commands')
            log(f'starting {launch.executable} as {scenario.fqn(launch.name)}')
            state.start(launch)
        source_started = state.monitor.now()
        log(f'all nodes connected; waiting for the {step.kind} step '
            f'({step.initial:g} -> {step.final:g}) at {step.time:g} s of the profile')
        key = 'disturbance' if step.kind == 'disturbance' else 'setpoint'
        records = state.monitor.records[key]

        def stepped():
            """Return whether a sample at the final value has arrived."""
            return any(abs(v - step.final) < abs(v - step.initial) for _, v in list(records))
        state.wait(stepped, step.time + STEP_MARGIN, f'the {step.kind} step')
        first = records[0][1]
        if abs(first - step.final) < abs(first - step.initial):
            raise OnlineError(
                f'the {step.kind} step happened before the monitor received the first '
                f"'{step.topic}' message (it was already {first:g}); the profile's step at "
                f'{step.time:g} s came too soon after the node started')
        t_step = next(t for t, v in list(records)
                      if abs(v - step.final) < abs(v - step.initial))
        log(f'step at {t_step - source_started:.3f} s after the last node connected; '
            f'recording {duration:g} s')
        end = t_step + duration + 3 * h
        state.wait(lambda: state.monitor.now() >= end, duration + 10.0, 'the end of the run')
        # One more plant diagnostics, so that its counters cover the whole window.
        state.wait(lambda: any(a > end for a, *_ in list(state.monitor.records['diagnostics'])),
                   3 * period + 2.0, "the plant's diagnostics after the run")
        inputs = [scenario.command_input] + ([scenario.disturbance_input]
                                             if scenario.disturbance_input else [])
        for name in inputs:
            if not state.plant_received(name, before=t_step + period + 0.05):
                problems.append(f"the plant's diagnostics did not show input '{name}' "
                                'received by the step (plus one diagnostics period)')
    finally:
        codes = state.stop()
    records = state.monitor.records
    trace = _trace(scenario, records, h)
    health = _health(scenario, records, trace, t_step, duration, scenario.publish_period)
    health.exit_codes = codes
    health.problems = problems + health.problems
    for name, status in codes.items():
        if status != 0:
            health.problems.append(
                f'node {name} exited with status {status} after SIGINT (expected 0)'
                if status is not None else f'node {name} did not exit after SIGINT (killed)')
    if health.healthy:
        shutil.rmtree(state.logdir, ignore_errors=True)
    else:
        health.problems.append(f'node logs: {state.logdir}')
    return trace, health


def _trace(scenario, records, h):
    """Return the run's :class:`Trace` from the monitor's records."""
    model_states = _state_names(scenario)
    if scenario.controlled_output in model_states and records['state']:
        output = Series.of((s, v) for s, v, _ in records['state'])
        how = 'the plant output at its frame stamps (state messages)'
    else:
        output = Series.of(records['output'])
        how = 'the plant output at its arrival'
    note = ('online, real time over ROS 2 topics: ' + how + ', the other signals at their '
            'arrival at the monitor')
    extra = {'stamps': np.array([s for s, _, _ in records['state']]),
             'stamp_arrivals': np.array([a for _, _, a in records['state']]),
             'diagnostics': records['diagnostics']}
    return Trace(mode='online', output=output, setpoint=Series.of(records['setpoint']),
                 measurement=Series.of(records['measurement']),
                 command=Series.of(records['command']),
                 disturbance=(Series.of(records['disturbance'])
                              if scenario.disturbance_input else None),
                 note=note, extra=extra)


def _state_names(scenario):
    """Return the plant model's state names for the scenario's parameters."""
    cls = MODELS[scenario.plant]
    names = {p.name for p in cls.parameters}
    model = cls(**{k: v for k, v in scenario.params['plant'].items() if k in names})
    return tuple(model.state_names)


def _after(sorted_times, times, strict=False):
    """Return, for each of ``times``, the first of ``sorted_times`` at (after) it, or NaN."""
    idx = np.searchsorted(sorted_times, times, side='right' if strict else 'left')
    out = np.full(len(times), np.nan)
    ok = idx < len(sorted_times)
    out[ok] = sorted_times[idx[ok]]
    return out


def latencies(stamps, measurements, commands, start, end):
    """
    Return the latency samples of the module docstring, as lists of seconds.

    Parameters
    ----------
    stamps : array_like
        Plant frame stamps [s].
    measurements, commands : array_like
        Arrival times [s] of measurements and commands.
    start, end : float
        The window [s]; only measurements and commands in it count.

    """
    stamps = np.unique(np.asarray(stamps, dtype=float))
    m = np.asarray(measurements, dtype=float)
    c = np.asarray(commands, dtype=float)
    m = m[(m >= start) & (m <= end)]
    c_all = np.sort(c)
    c = c_all[(c_all >= start) & (c_all <= end)]
    out = {}
    if stamps.size and m.size:
        idx = np.searchsorted(stamps, m, side='right') - 1
        ok = idx >= 0
        out['plant_sensor'] = list(m[ok] - stamps[idx[ok]])
    else:
        out['plant_sensor'] = []
    nxt = _after(c_all, m, strict=True)
    ok = np.isfinite(nxt)
    out['sensor_command'] = list(nxt[ok] - m[ok])
    frame = _after(stamps, c)
    ok = np.isfinite(frame)
    out['command_plant'] = list(frame[ok] - c[ok])
    chain = _after(stamps, nxt[np.isfinite(nxt)])
    base = m[np.isfinite(nxt)]
    ok = np.isfinite(chain)
    out['loop'] = list(chain[ok] - base[ok])
    return out


def _health(scenario, records, trace, t_step, duration, h):
    """Return the :class:`Health` of a finished run (``h``: time between published frames)."""
    health = Health()
    end = t_step + duration
    diags = records['diagnostics']
    if diags:
        _, level, message, values = diags[-1]
        health.plant = dict(values)
        if level >= 2 or values.get('fault'):
            health.problems.append(f'plant fault: {values.get("fault") or message}')
        if values.get('mode') != 'running':
            health.problems.append(f"plant mode '{values.get('mode')}' at the end (not running)")
        before = [v for a, _, _, v in diags if a <= t_step]
        for key in ('slips', 'slipped_frames', 'late_callbacks', 'catch_up_frames'):
            total = _diag_value(values, key) or 0.0
            base = (_diag_value(before[-1], key) or 0.0) if before else 0.0
            health.window[key] = int(total - base)
            health.before_step[key] = int(base)
        if health.window['slips']:
            health.problems.append(
                f"the plant slipped {health.window['slips']} time(s) after the step "
                f"({health.window['slipped_frames']} frames): it fell behind real time by "
                'more than max_catch_up_frames')
        rtfs = [_diag_value(v, 'real_time_factor') for a, _, _, v in diags
                if t_step <= a <= end + 1.5 * DIAGNOSTICS_PERIOD]
        rtfs = [r for r in rtfs if r is not None]
        health.rtf_min = min(rtfs) if rtfs else None
    else:
        health.problems.append('no diagnostics from the plant')
    for arrival, _, _, values in records['controller']:
        if t_step <= arrival <= end and values.get('stale') == 'true':
            health.problems.append('the controller had a stale measurement during the run')
            break
    stamps = trace.extra['stamps']
    arrivals = trace.extra['stamp_arrivals']
    k = (stamps >= t_step) & (stamps <= end)
    window = np.unique(stamps[k])
    health.frames_received = int(window.size)
    if window.size >= 2:
        expected = int(round((window[-1] - window[0]) / h)) + 1
        health.frames_missing = max(0, expected - int(window.size))
        span = arrivals[k].max() - arrivals[k].min()
        health.rtf_stamps = float((window[-1] - window[0]) / span) if span > 0 else None
    health.latency = latencies(stamps, trace.measurement.t, trace.command.t, t_step, end)
    bounds = {'plant_sensor': h + LATENCY_SLACK,
              'loop': scenario.sample_time('controller') + h + LATENCY_SLACK}
    health.beyond_model = sum(int(np.sum(np.asarray(health.latency[k]) > bound))
                              for k, bound in bounds.items())
    health.latency_samples = sum(len(health.latency[k]) for k in bounds)
    return health
