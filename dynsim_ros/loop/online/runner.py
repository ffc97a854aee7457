"""
The closed loop of a scenario in real time, over ROS 2 topics between processes.

:func:`run` starts the scenario's node executables one by one
(:mod:`dynsim_ros.loop.online.processes`), waits until each is connected to the
monitor (:mod:`dynsim_ros.loop.online.monitor`), waits for the step and the
scenario's duration after it, stops the nodes with SIGINT and judges the
records (:mod:`dynsim_ros.loop.judging.health`); scheduled faults
(:mod:`dynsim_ros.loop.scenario.fault_schedule`) are parameter sets on the running
nodes at their times after the step.  Under the ``clock`` node (``paced``,
``lockstep``) the clock starts first, paused, and runs once every node is
connected (:mod:`dynsim_ros.loop.scenario.clocked`); an external controller is
waited for (:mod:`dynsim_ros.loop.online.external`).  What is measured and when a
run is healthy: ``doc/loop.md``, ``doc/clock.md``.
"""

import contextlib
import json
import os
import pathlib
import shutil
import tempfile
import time

from dynsim_ros.loop.judging.health import input_fed
from dynsim_ros.loop.judging.verdict import diagnostics_period, fault_events, judge
from dynsim_ros.loop.online.external import (
    controller_argv, external_controllers, SetpointSource, unmatched)
from dynsim_ros.loop.online.monitor import lacking, MonitorThread
from dynsim_ros.loop.online.processes import (
    command_line, executable, HOST, hosted_command_line, lockstep_environment, NodeProcess,
    OnlineError, stop_all)
from dynsim_ros.loop.scenario import clocked, NodeLaunch
from dynsim_ros.nodes.service_calls import call
from dynsim_ros.params.spec import as_list
from dynsim_ros.runtime.diagnostics import CLOCK, CONTROLLER, PLANT, SIGNAL
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import SetBool

#: Longest wait for one node to start and connect [s].
START_TIMEOUT = 30.0
#: Extra wait for the step beyond its profile time [s].
STEP_MARGIN = 20.0
#: Frames recorded after the judged window, so that its last samples have arrived.
END_FRAMES = 3
#: Extra wall seconds for the end of a run (or a fault's time) beyond its expected time [s].
END_MARGIN = 10.0
#: After the run, wait this many diagnostics periods plus DIAGNOSTICS_MARGIN for the
#: plant's next diagnostics.
DIAGNOSTICS_WAITS = 3
DIAGNOSTICS_MARGIN = 2.0  # [s]
#: Longest wait for an external controller to appear in the graph [s].
EXTERNAL_TIMEOUT = 30.0
#: Slowest lockstep rate the runner waits for (simulated s per wall s) before it gives up.
LOCKSTEP_MIN_RATE = 0.05
#: Wall time the graph settles after every node is connected, before a clock starts [s].
SETTLE_TIME = 0.5
#: Under a clock: no new message for this long after the pause means the loop is quiet [s].
QUIET_TIME = 0.1
#: The records that show the loop's traffic.
TRAFFIC = ('setpoint', 'measurement', 'command', 'output', 'state')
#: Longest wait for the pause and the quiet before the nodes are stopped anyway [s].
QUIET_TIMEOUT = 3.0
#: The same with an external controller, once the runner sees it matched: its links to our
#: sensor and plant are between other processes, invisible here (doc/clock.md) [s].
EXTERNAL_SETTLE_TIME = 2.0
#: Lockstep: run our nodes in one process (:data:`HOST`) with ``DYNSIM_LOCKSTEP_HOSTED=1``.
#: Off by default: it costs less CPU per tick, but on a machine shared with other work one
#: process gets less CPU than several, and measured slower there (BENCHMARKS.md).
HOSTED = os.environ.get('DYNSIM_LOCKSTEP_HOSTED', '0') == '1'
#: Name of the user's controller process in the run's health and logs.
USER_CONTROLLER = 'user controller'


class WaitTimeout(OnlineError):
    """A wait of the runner ran out of time (the message says for what)."""


@contextlib.contextmanager
def _environment(values):
    """Set the environment variables ``values`` for the block (the runner's own DDS)."""
    before = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class _Run:
    """The state of one online run (processes and the monitor's thread)."""

    def __init__(self, scenario, writer=None, plan=None, log=None):
        self.scenario = scenario
        self.plan = plan = plan or clocked.plan(scenario)
        self.log = log or (lambda text: None)
        self.processes = []
        self.clients = {}
        self.writer = writer
        origin = time.time_ns()
        self.logdir = pathlib.Path(tempfile.mkdtemp(prefix=f'dynsim_loop_{scenario.name}_'))
        if writer is not None:
            from dynsim_ros.recording.run_record import run_metadata, RUN_RECORD
            writer.add_metadata(RUN_RECORD, run_metadata(scenario, origin, self.logdir))
        extra = ((lambda context: SetpointSource(scenario, context, plan))
                 if plan.controller == 'external' else None)
        #: Lockstep: every process of the run gets the lockstep Fast DDS profile.
        self.env = lockstep_environment() if plan.clock == 'lockstep' else {}
        with _environment(self.env):
            self.spinner = MonitorThread(scenario, origin, writer, sim_time=plan.clocked,
                                         lockstep=plan.clock == 'lockstep', extra=extra)
        self.monitor = self.spinner.monitor
        self.extra_args = []
        if plan.clocked:
            path = self.logdir / 'clocked_nodes.yaml'
            path.write_text(plan.params_yaml(scenario))
            self.extra_args = ['--params-file', str(path)]
        self.started_wall = None
        self.pause_client = None

    def check_processes(self):
        """Raise OnlineError when a started node has exited."""
        for proc in self.processes:
            status = proc.exited()
            if status is not None:
                raise OnlineError(
                    f'node {proc.name} ({proc.launch.executable}) exited with status {status} '
                    f'before the run ended: {proc.error_line()} (log: {proc.log_path})')

    def advance(self, seconds):
        """Let the monitor's thread take messages for ``seconds``, watching the nodes."""
        self.check_processes()
        time.sleep(seconds)

    def call(self, send, timeout, what):
        """Send a repeatable request until it is answered; return the answer."""
        try:
            return call(send, self.advance, timeout, what)
        except TimeoutError as err:
            raise OnlineError(str(err)) from None

    def wait(self, condition, timeout, what):
        """Wait until ``condition()`` is true, watching the nodes; raise on timeout."""
        deadline = time.monotonic() + timeout
        while True:
            self.check_processes()
            if condition():
                return
            if time.monotonic() > deadline:
                raise WaitTimeout(f'timed out after {timeout:g} s waiting for {what}')
            time.sleep(0.02)

    def start(self, launch):
        """Start one node and wait until it is connected."""
        self.wait_connected(self.spawn(launch))

    def spawn(self, launch):
        """Start one node's process; return it."""
        argv = command_line(self.scenario, launch) + self.extra_args
        self.processes.append(NodeProcess(launch, argv, self.logdir, env=self.env))
        return self.processes[-1]

    def spawn_hosted(self, launches):
        """Start the nodes of ``launches`` in one process (:data:`HOST`); return their views."""
        argv = hosted_command_line(self.scenario, launches) + self.extra_args
        host = NodeProcess(launches[0], argv, self.logdir, log_name=HOST, env=self.env)
        procs = [host] + [host.sharing(launch) for launch in launches[1:]]
        self.processes += procs
        return procs

    def wait_connected(self, proc):
        """Wait until the node of ``proc`` is in the graph and has been heard."""
        launch = proc.launch
        missing = ['']

        def connected():
            """Return whether the node is in the graph and has been heard."""
            missing[0] = lacking(self.monitor, self.scenario, launch, self.plan.clocked)
            return not missing[0]
        try:
            self.wait(connected, START_TIMEOUT, f'node {launch.name}')
        except WaitTimeout:
            raise OnlineError(f'node {launch.name} did not connect within '
                              f'{START_TIMEOUT:g} s (still missing {missing[0]}); log: '
                              f'{proc.log_path}') from None

    def start_clock(self):
        """Start the clock node, paused, and wait for its services."""
        path = self.logdir / 'clock.yaml'
        path.write_text(self.plan.clock_yaml())
        launch = NodeLaunch(CLOCK, clocked.CLOCK_NODE, clocked.CLOCK_NODE)
        self.processes.append(NodeProcess(
            launch, [executable(clocked.CLOCK_NODE), '--ros-args', '--params-file', str(path)],
            self.logdir, env=self.env))
        self.pause_client = self.monitor.create_client(SetBool, f'/{clocked.CLOCK_NODE}/pause')
        self.wait(self.pause_client.service_is_ready, START_TIMEOUT, 'the clock node')

    def start_user_controller(self, command):
        """Start the user's controller command in the scenario's namespace."""
        argv = controller_argv(command, self.scenario, self.plan.clocked)
        launch = NodeLaunch(CONTROLLER, argv[0], USER_CONTROLLER)
        try:
            # The user's node too: its readers then acknowledge our samples at once.
            proc = NodeProcess(launch, argv, self.logdir, log_name='user_controller',
                               env=self.env)
        except OSError as err:      # removed or made unrunnable since it was checked
            raise OnlineError(f"the controller command's program '{argv[0]}' cannot be "
                              f'started: {err.strerror}') from None
        self.processes.append(proc)

    def wait_external(self, timeout):
        """Wait for a node that subscribes measurement and setpoint and publishes command."""
        ns = self.scenario.namespace
        try:
            self.wait(lambda: external_controllers(self.monitor, ns), timeout,
                      'the external controller')
        except WaitTimeout:
            raise OnlineError(
                f'no external controller within {timeout:g} s: waited for a node that '
                f'subscribes {ns}/measurement and {ns}/setpoint and publishes {ns}/command '
                f'(start it with --ros-args -r __ns:={ns}'
                + (' -p use_sim_time:=true' if self.plan.clocked else '') + ')') from None
        self.log(f"external controller: {', '.join(external_controllers(self.monitor, ns))}")
        lacking_now = ['']

        def matched():
            """Return whether the runner sees the controller's connections matched."""
            lacking_now[0] = unmatched(self.monitor, ns, self.spinner.extra.publisher)
            return not lacking_now[0]
        try:
            self.wait(matched, timeout, 'the external controller to match')
        except WaitTimeout:
            raise OnlineError(
                f'the external controller did not connect within {timeout:g} s: waited for '
                f'{lacking_now[0]} (topics {ns}/measurement, {ns}/setpoint, '
                f'{ns}/command)') from None

    def run_clock(self):
        """Let the paused clock run (every node is connected)."""
        time.sleep(EXTERNAL_SETTLE_TIME if self.plan.controller == 'external' else SETTLE_TIME)
        self.call(lambda: self.pause_client.call_async(SetBool.Request(data=False)),
                  START_TIMEOUT, 'the clock (resume)')
        self.started_wall = time.monotonic()

    def plant_received(self, input_name, before=None):
        """Return whether a plant diagnostics (arrived by ``before``) shows ``input_name`` fed."""
        return input_fed(self.monitor.records['diagnostics'], input_name, before)

    def record_parameters(self):
        """Write every node's parameters, as the node applies them, into the bag."""
        from dynsim_ros.nodes.recorder import fetch_parameters
        from dynsim_ros.recording.run_record import PARAMS_RECORD
        values = {}
        for proc in self.processes:
            fqn = self.scenario.fqn(proc.name)
            got = fetch_parameters(self.monitor, fqn)
            values[fqn] = json.dumps(got, sort_keys=True) if got is not None else 'unknown'
        self.writer.add_metadata(PARAMS_RECORD, values)

    def parameter_client(self, role):
        """Return ``(fqn, client)`` of the parameter services of a node, ready to use."""
        node_name = self.scenario.plant if role == PLANT else role
        fqn = self.scenario.fqn(node_name)
        if fqn not in self.clients:
            client = AsyncParameterClient(self.monitor, fqn)
            self.wait(client.services_are_ready, START_TIMEOUT,
                      f'the parameter services of {fqn}')
            self.clients[fqn] = client
        return fqn, self.clients[fqn]

    def set_parameters(self, role, params):
        """Set ``params`` on the running node of ``role`` (a scheduled fault); raise if refused."""
        fqn, client = self.parameter_client(role)
        request = [Parameter(k, value=as_list(v))
                   for k, v in params.items()]
        answer = self.call(lambda: client.set_parameters(request), START_TIMEOUT,
                           f'{fqn} (a parameter change)')
        for name, result in zip(params, answer.results):
            if not result.successful:
                raise OnlineError(f'{fqn} refused the scheduled {name}: {result.reason}')

    def pause_clock(self):
        """
        Pause a running clock and wait until the loop's traffic has ended.

        Our nodes and a user's controller then get SIGINT with no message in
        flight: an rclpy node interrupted while it takes a message can exit
        with status 1 (the interrupt lands inside the message conversion),
        which the run would count against the loop; machine load only made
        that more likely.
        """
        if self.pause_client is None or self.started_wall is None:
            return
        deadline = time.monotonic() + QUIET_TIMEOUT
        try:
            call(lambda: self.pause_client.call_async(SetBool.Request(data=True)),
                 time.sleep, QUIET_TIMEOUT, 'the clock (pause)')
        except TimeoutError:
            pass  # the traffic is waited for all the same
        counts = None
        while time.monotonic() < deadline:
            now = [len(self.monitor.records[key]) for key in TRAFFIC]
            if now == counts:
                return
            counts = now
            time.sleep(QUIET_TIME)

    def stop(self):
        """Stop every node (last started first), the monitor and a recording; return exit codes."""
        try:
            self.pause_clock()
        except Exception as err:  # noqa: B902 - the nodes are stopped whatever happens
            self.log(f'could not pause the clock before stopping: {err}')
        codes = stop_all(self.processes)
        try:
            self.spinner.shutdown()
        finally:
            if self.writer is not None:
                from dynsim_ros.recording.run_record import end_metadata, RUN_END_RECORD
                self.writer.add_metadata(RUN_END_RECORD, end_metadata(codes))
                self.writer.close()
        return codes


def run(scenario, log=None, writer=None, clock='wall', real_time_factor=1.0,
        controller='builtin', controller_command=None, external_timeout=EXTERNAL_TIMEOUT):
    """
    Run the scenario over ROS 2 topics; return ``(trace, health)``.

    Records the scenario's ``duration`` after the step (load the scenario
    with another ``duration`` to shorten or lengthen a run).

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The loaded scenario.
    log : callable, optional
        ``log(text)`` gets progress lines (default: none).
    writer : dynsim_ros.recording.bag.BagWriter, optional
        Record every topic of the scenario's namespace, ``/diagnostics`` and
        ``/clock`` into this bag, with the run's description
        (:mod:`dynsim_ros.loop.online.replay`); the monitor then reads the
        recording's subscriptions.  The bag is finished however the run ends.
    clock : str
        ``wall`` (the system clock), ``paced`` or ``lockstep`` (every node
        with ``use_sim_time`` under the clock node; ``doc/clock.md``).
    real_time_factor : float
        The paced clock's rate.
    controller : str
        ``builtin`` (our controller node) or ``external``: the runner
        publishes the setpoint profile and waits for the user's controller.
    controller_command : str, optional
        A command that starts the user's controller (implies ``external``);
        the runner adds the namespace and ``use_sim_time`` and stops it with
        SIGINT at the end.
    external_timeout : float
        Wall seconds to wait for the external controller to appear.

    Returns
    -------
    trace : dynsim_ros.loop.judging.traces.Trace
        The recorded signals (lockstep: at their producers' instants).
    health : dynsim_ros.loop.judging.health.Health
        The run's health, exit codes, problems, wall and simulated time.

    Raises
    ------
    OnlineError
        When a node fails to start or exits early, does not connect, or the
        step is not observed; the message says which node and why.
    ValueError
        For an unknown clock or controller, or a command that cannot be split.

    """
    log = log or (lambda text: None)
    if controller_command is not None:
        controller = 'external'
        controller_argv(controller_command, scenario, False)
    plan = clocked.plan(scenario, clock, real_time_factor, controller)
    # Wall seconds per simulated second the runner is willing to wait.
    slowness = {'wall': 1.0, 'paced': 1.0 / float(real_time_factor),
                'lockstep': 1.0 / LOCKSTEP_MIN_RATE}[clock]
    state = _Run(scenario, writer, plan, log)
    codes = {}
    try:
        _start_nodes(state, controller_command, external_timeout)
        t_step = _wait_for_step(state, slowness)
        end = t_step + scenario.duration + END_FRAMES * scenario.step_size
        _apply_faults(state, t_step, end, slowness)
        state.wait(lambda: state.monitor.now() >= end,
                   scenario.duration * slowness + END_MARGIN, 'the end of the run')
        wall_end = time.monotonic()
        # One more plant diagnostics, so that its counters cover the whole window.
        period = diagnostics_period(scenario)
        state.wait(lambda: any(a > end for a, *_ in list(state.monitor.records['diagnostics'])),
                   DIAGNOSTICS_WAITS * period + DIAGNOSTICS_MARGIN,
                   "the plant's diagnostics after the run")
    finally:
        codes = state.stop()
    return _judged(state, t_step, codes, wall_end)


def _start_nodes(state, controller_command, external_timeout):
    """Start the clock and the nodes, wait until all are connected, start the clock."""
    scenario, plan, log = state.scenario, state.plan, state.log
    if plan.clocked:
        log(f'starting the clock ({plan.clock}, paused until every node is connected)')
        state.start_clock()
    # The nodes start together (their start-up takes most of a loop's set-up time),
    # except that in wall time the disturbance's signal node starts once the
    # controller closes the loop, as its profile's clock starts with it.
    launches = [launch for launch in scenario.nodes()
                if not (launch.role == CONTROLLER and plan.controller == 'external')]
    later = [launch for launch in launches if launch.role == SIGNAL and not plan.clocked]
    started = []
    # Lockstep: our nodes in one process, so that a tick goes from node to node
    # without a hop between processes (an external controller stays its own process).
    hosted = ([launch for launch in launches if launch not in later]
              if plan.clock == 'lockstep' and HOSTED else [])
    if hosted:
        log(f"starting {', '.join(launch.executable for launch in hosted)} in one "
            f'{HOST} process in {scenario.namespace}')
        started += state.spawn_hosted(hosted)
    for launch in [launch for launch in launches if launch not in later + hosted]:
        log(f'starting {launch.executable} as {scenario.fqn(launch.name)}')
        started.append(state.spawn(launch))
    for proc in started:
        state.wait_connected(proc)
    for launch in later:
        state.wait(lambda: state.plant_received(scenario.command_input),
                   START_TIMEOUT, 'the plant to receive commands')
        log(f'starting {launch.executable} as {scenario.fqn(launch.name)}')
        state.start(launch)
    for role in sorted({fault.node for fault in scenario.faults}):
        state.parameter_client(role)      # discovered before the step, not after
    if controller_command is not None:
        log(f'starting the controller: {controller_command}')
        state.start_user_controller(controller_command)
    if plan.controller == 'external':
        state.wait_external(external_timeout)
        state.spinner.extra.go()
    if plan.clocked:
        state.run_clock()
    else:
        state.started_wall = time.monotonic()


def _wait_for_step(state, slowness):
    """Wait for the scenario's step at the monitor; return its time [s, monitor clock]."""
    step, log = state.scenario.step, state.log
    source_started = state.monitor.now()
    if state.writer is not None:
        state.record_parameters()
    log(f'all nodes connected; waiting for the {step.kind} step '
        f'({step.initial:g} -> {step.final:g}) at {step.time:g} s of the profile')
    records = state.monitor.records['disturbance' if step.kind == 'disturbance' else 'setpoint']

    def at_final(value):
        """Return whether a sample is nearer the step's final value than its initial one."""
        return abs(value - step.final) < abs(value - step.initial)
    state.wait(lambda: any(at_final(v) for _, v in list(records)),
               step.time * slowness + STEP_MARGIN, f'the {step.kind} step')
    first = records[0][1]
    if at_final(first):
        raise OnlineError(
            f'the {step.kind} step happened before the monitor received the first '
            f"'{step.topic}' message (it was already {first:g}); the profile's step at "
            f'{step.time:g} s came too soon after the node started')
    t_step = next(t for t, v in list(records) if at_final(v))
    log(f'step at {t_step - source_started:.3f} s after the last node connected; '
        f'recording {state.scenario.duration:g} s')
    return t_step


def _apply_faults(state, t_step, end, slowness):
    """Set each scheduled fault's parameters on its node at its time, up to ``end``."""
    scenario = state.scenario
    for when, fault, params in fault_events(scenario, t_step):
        if when >= end:
            break
        state.wait(lambda: state.monitor.now() >= when,
                   scenario.duration * slowness + END_MARGIN, f'the time of fault {fault.label}')
        state.set_parameters(fault.node, params)
        state.log(f'fault {fault.label}: set {params} at '
                  f'{state.monitor.now() - t_step:.3f} s after the step')


def _judged(state, t_step, codes, wall_end):
    """Return ``(trace, health)`` of the finished run; remove the logs of a healthy one."""
    scenario, plan = state.scenario, state.plan
    trace, health = judge(scenario, state.monitor.records, t_step, codes, state.logdir, plan,
                          state.monitor.wall)
    health.wall_time = wall_end - state.started_wall
    end = t_step + scenario.duration + END_FRAMES * scenario.step_size
    if plan.clock == 'lockstep':
        # Our nodes may run ahead of /clock (lockstep_lead), so the monitor hears the step
        # before its clock reaches it; the trace has the step's exact time.
        end = trace.step_time(scenario.step) + scenario.duration + END_FRAMES * scenario.step_size
    health.sim_time = end if plan.clocked else health.wall_time
    if not health.healthy:
        for proc in state.processes:
            if proc.name == USER_CONTROLLER:
                health.problems.insert(-1, 'user controller output:\n' + proc.output_tail())
    if health.healthy:
        shutil.rmtree(state.logdir, ignore_errors=True)
    return trace, health
