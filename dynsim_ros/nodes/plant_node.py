"""
The plant node: one model stepped in real time on the node's clock.

:class:`PlantNode` declares its parameters from
:mod:`dynsim_ros.settings.plant`, builds its simulation with
:func:`dynsim_ros.settings.plant_setup.setup_plant`, runs the frames that a
:class:`dynsim_ros.runtime.scheduling.FrameScheduler` makes due on each timer
tick, and publishes states, outputs, a ``JointState`` and its status;
``main_<plant>`` (one per registered plant) are the console scripts.
User manual (topics, services, parameters, timing, diagnostics keys):
``doc/plant.md``.
"""

import sys
import time

from dynsim_ros.faults.actuator import ActuatorFaults
from dynsim_ros.models import model_class, MODELS
from dynsim_ros.nodes.common import (
    ParameterBinding, params_files, refuse_unknown_overrides, run_node, StartupError,
    WARN_PERIOD)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, publisher, subscription
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.params.paramfile import ParamFileError, read_blocks
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import input_key, NOT_AVAILABLE, PLANT, PlantKeys
from dynsim_ros.runtime.frame_guard import advance_guarded, all_finite, outputs_guarded
from dynsim_ros.runtime.input_stream import InputStream
from dynsim_ros.runtime.plant_health import (
    assess, FAULT, FINISHED, PAUSED, RUNNING, WAITING)
from dynsim_ros.runtime.scheduling import Due, FrameScheduler
from dynsim_ros.runtime.timing_stats import TimingStats
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.plant import all_parameters, fault_parameters
from dynsim_ros.settings.plant_setup import setup_plant, UNSTABLE_NOTE
import numpy as np
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

#: History depth of the state and value publishers: a burst of catch-up
#: frames (a late wake-up, a /clock step of many frames) reaches a
#: subscriber whose own queue is deep enough.
FRAME_QUEUE = 1000

#: The lockstep parameters (settings/clock.py), which the plant setup does not take.
_LOCKSTEP_NAMES = {p.name for p in LOCKSTEP_PARAMETERS}


def _names(model):
    """Return the model's ``(state, input, output)`` names."""
    return tuple(model.state_names), tuple(model.input_names), tuple(model.output_names)


def _labelled(model, names):
    """Return ``names`` joined by commas, each with its SI unit, e.g. ``level [m]``."""
    return ', '.join(f'{n} [{model.unit(n)}]' if model.unit(n) else n for n in names)


class PlantNode(Node):
    """
    Step one plant model in real time and publish its states and outputs.

    Parameters
    ----------
    plant : str
        A name of :data:`dynsim_ros.models.MODELS`.
    node_name : str, optional
        Default: ``plant``.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``namespace``, ``context``,
        ``parameter_overrides``, ``cli_args``, ...).

    Raises
    ------
    dynsim_ros.nodes.common.StartupError
        For a parameter value that is not allowed or an unknown parameter.

    """

    def __init__(self, plant, node_name=None, **kwargs):
        try:
            cls = model_class(plant)
        except ValueError as err:
            raise StartupError(str(err)) from None
        super().__init__(node_name or plant, **kwargs)
        self._plant = plant
        self._cls = cls
        self._sim = None
        self._apply_bare_key_files(kwargs.get('cli_args'),
                                   kwargs.get('use_global_arguments', True))
        # The values given decide the parameters of some plants (an fmu's
        # come from the file its fmu_path names).
        specs = all_parameters(plant, {name: param.value for name, param
                                       in self._parameter_overrides.items()
                                       if name not in _LOCKSTEP_NAMES}) + LOCKSTEP_PARAMETERS
        self._params = ParameterBinding(self, specs, check=self._check,
                                        on_change=self._on_change)
        values = self._params.values
        setup = self._build(values)
        self._report, self._accuracy = setup.report, setup.accuracy
        self._actuators = ActuatorFaults(setup.model.input_names)
        self._fault_params = ParameterBinding(
            self, fault_parameters(setup.model), check=self._actuators.check,
            on_change=lambda changed: self._configure_faults())
        refuse_unknown_overrides(self, f'the {plant} plant node')
        self._h = setup.step_size
        self._h_ns = round(self._h * 1e9)
        self._sim = setup.simulation
        self._states, self._input_names, self._outputs = _names(setup.model)
        self._topics = tuple(dict.fromkeys(self._states + self._outputs))
        self._scheduler = FrameScheduler(self._h_ns, values['max_catch_up_frames'])
        self._stats = TimingStats(self._h)
        self._inputs = InputStream(
            self._input_names, [setup.model.input_range(n) for n in self._input_names],
            values['failsafe_inputs'], round(values['input_timeout'] * 1e9))
        self._good_u = self._inputs.failsafe   # inputs of the last frame with a finite result
        self._configure_faults()
        self._fault = None
        self._finished = False
        self._window_running = False
        self._stale = set()
        self._ever_started = False

        lockstep = values['lockstep']
        self._state_pub = publisher(self, JointState, topics.STATE, FRAME_QUEUE, lockstep)
        self._value_pubs = {name: publisher(self, Float64, name, FRAME_QUEUE, lockstep)
                            for name in self._topics}
        self._status_pub = StatusPublisher(self, PLANT)
        self._subs = [subscription(
            self, Float64, name, lambda msg, name=name: self._on_input(name, msg), 10,
            lockstep) for name in self._input_names]
        self._reset_srv = self.create_service(Trigger, topics.RESET, self._on_reset)
        self._pause_srv = self.create_service(SetBool, 'pause', self._on_pause)

        self._follower = None
        if values['lockstep']:
            # An input without a stream has no producer in the loop: it keeps its
            # failsafe value (a sample someone sends counts by arrival).
            self._counted = lockstep_inputs(self, values, self._input_names, every=False)
            self._follower = Follower(self, values, self._h_ns, self._lockstep_ready,
                                      self._lockstep_frame, self._lockstep_restart)
        self._diag_timer = self.create_timer(
            values['diagnostics_period'], self._publish_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._timer = self._wake = self._jump_handle = None
        if self._follower is None:
            self._timer = self.create_timer(self._h, self._tick)
            self._timer.timer_period_ns = self._h_ns
        # A simulated clock wakes the node on every /clock message: a guard
        # condition triggered by the clock's jump callback runs the frames
        # in the executor, so each clock step runs exactly its frames.  In
        # real time the clock never jumps: no guard condition, so the node
        # also runs on executors without them (plant_host's events executor).
        # In lockstep the node's own /clock subscription drives it.
        if self._follower is None and self.get_parameter('use_sim_time').value:
            self._wake = self.create_guard_condition(self._tick)
            self._jump_handle = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1),
                              min_backward=Duration(nanoseconds=-1), on_clock_change=True),
                post_callback=lambda jump: self._wake.trigger())
        # A real-time plant stays on the single-threaded executor: on rclpy's events
        # executor (about half the CPU per 100 Hz frame) a flood of input messages
        # delayed its frame timer into a slip (test_reliability_flood).  Lockstep
        # nodes use it (nodes/lockstep.py).
        self._log_start()

    @property
    def wakes_on_clock(self):
        """Whether a guard condition wakes the node on each /clock message (use_sim_time)."""
        return self._wake is not None

    def destroy_node(self):
        """Stop listening to clock jumps, then destroy the node."""
        handle, self._jump_handle = getattr(self, '_jump_handle', None), None
        if handle is not None:
            handle.unregister()
        return super().destroy_node()

    # ----------------------------------------------------------------- set-up

    def _apply_bare_key_files(self, cli_args, use_global):
        """Add the parameters of params-file blocks keyed by this node's bare name."""
        if self.get_namespace() == '/':
            return  # rcl applies bare keys itself
        args = list(cli_args or ())
        if use_global:
            args = list(sys.argv[1:]) + args
        overrides = self._parameter_overrides
        extra = {}
        for path in params_files(args):
            try:
                blocks = read_blocks(path)
            except ParamFileError:
                continue  # rcl has already refused an unreadable file
            for key, params in blocks:
                if key == self.get_name():
                    extra.update(params)
        for name, value in extra.items():
            if name not in overrides:
                try:
                    overrides[name] = Parameter(name, value=list(value)
                                                if isinstance(value, tuple) else value)
                except TypeError:
                    raise StartupError(str(ParameterError(
                        name, value, 'a number, string, boolean or list of them'))) from None

    def _log_start(self):
        """Log what runs, and warn about an allowed unstable step."""
        r, e = self._report, self._accuracy.root_error
        self.get_logger().info(
            f"{self._plant} plant: integrator {self._params['integrator']}, input policy "
            f"{self._params['input_policy']}, step {self._h:g} s, stability margin "
            f"{r.margin:.3g}, root error {NOT_AVAILABLE if e is None else f'{e:.3g}'}; "
            f'inputs {_labelled(self._sim.model, self._input_names)}; '
            f'publishing {_labelled(self._sim.model, self._topics)} and state'
            + (f'; {self._sim.model.summary()}' if self._sim.model.summary() else ''))
        if not r.stable:
            self.get_logger().warn(r.message + UNSTABLE_NOTE)

    # ------------------------------------------------------------- parameters

    def _build(self, values):
        """
        Return the :class:`~dynsim_ros.settings.plant_setup.PlantSetup` of ``values``.

        Raises
        ------
        ValueError
            For a combination that cannot run (see
            :func:`~dynsim_ros.settings.plant_setup.setup_plant`), or, at run
            time, for other state, input or output names than at start.

        """
        setup = setup_plant(self._plant, {k: v for k, v in values.items()
                                          if k not in _LOCKSTEP_NAMES})
        names = _names(setup.model)
        if self._sim is not None and names != (self._states, self._input_names, self._outputs):
            raise ParameterError('names', [list(n) for n in names],
                                 'the same state, input and output names as at start '
                                 '(they fix the topics); restart the node to change them')
        return setup

    def _check(self, values):
        """Raise ValueError for parameter values that cannot run (the binding's check)."""
        self._build(values)

    def _on_change(self, changed):
        """Apply an accepted run-time change from the next step computed on."""
        values = self._params.values
        setup = self._build(values)
        model_names = {p.name for p in self._sim.model.parameters}
        self._sim.replace(
            model=setup.model if model_names & set(changed) else None,
            integrator=setup.integrator if 'integrator' in changed else None,
            policy=setup.policy if 'input_policy' in changed else None)
        if model_names & set(changed):
            self._inputs.ranges = tuple(setup.model.input_range(n) for n in self._input_names)
        self._report, self._accuracy = setup.report, setup.accuracy
        self._scheduler.max_catch_up = values['max_catch_up_frames']
        self._inputs.timeout = round(values['input_timeout'] * 1e9)
        self._inputs.failsafe = values['failsafe_inputs']
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{k} = {list(v) if isinstance(v, tuple) else v!r}' for k, v in changed.items()))
        if setup.warning:
            self.get_logger().warn(setup.warning)

    def _configure_faults(self):
        """Put the actuator faults of the parameters in force now; log each change once."""
        t = self._now() * 1e-9
        for fault, before in self._actuators.configure(self._fault_params.values, t):
            if fault.active:
                self.get_logger().warn(f"actuator fault on input '{fault.name}': "
                                       f'{fault.describe()}')
            else:
                self.get_logger().info(f"actuator fault '{before}' on input '{fault.name}' "
                                       f'cleared at t = {t:.6g} s')

    # ------------------------------------------------------------------ inputs

    def _now(self):
        """Return the node clock's reading [ns]."""
        return self.get_clock().now().nanoseconds

    def _on_input(self, name, msg):
        """Input subscription: keep a valid sample, ignore and count a bad one."""
        if self._follower is not None and name in self._counted:
            # Lockstep: the sample belongs to its producer's instant, by count; it is
            # in force just after that instant (so a frame at it still has the old one).
            instant = self._counted[name].add(msg.data)
            at = (self._follower.start or 0) + instant + 1
            reason = self._inputs.offer(name, msg.data, at, ordered=False)
            self._follower.run()
        else:
            reason = self._inputs.offer(name, msg.data, self._now())
        if reason is not None:
            self.get_logger().warn(
                f"input '{name}' sample {reason}; ignored, the previous sample stays "
                f'({self._inputs.rejected[name]} rejected so far)',
                throttle_duration_sec=WARN_PERIOD)

    @property
    def inputs(self):
        """Return the node's :class:`~dynsim_ros.runtime.input_stream.InputStream` (read only)."""
        return self._inputs

    @property
    def input_names(self):
        """Return the input names (the input topics)."""
        return self._input_names

    @property
    def state_names(self):
        """Return the state names."""
        return self._states

    @property
    def output_names(self):
        """Return the output names."""
        return self._outputs

    @property
    def value_topics(self):
        """Return the names of the Float64 state and output topics."""
        return self._topics

    @property
    def simulation(self):
        """Return the node's :class:`dynsim_ros.numerics.simulation.Simulation` (read it only)."""
        return self._sim

    # ------------------------------------------------------------------ frames

    @property
    def frame(self):
        """Return the index of the next frame to publish."""
        return self._scheduler.next_frame

    def _sim_time(self):
        """Return whether the node follows a simulated clock."""
        return self.get_clock().ros_time_is_active

    def _tick(self):
        """Timer / clock wake-up: run every frame due now."""
        sched = self._scheduler
        if sched.paused or self._finished or self._follower is not None:
            return
        now = self._now()
        if now == 0 and self._sim_time():
            return  # no /clock yet
        if not sched.started:
            self._anchor(now, first=not self._ever_started)
        due = sched.due(now, slip=not self._sim_time())
        if due.backward:
            self._inputs.clock_reset(now)
            self._timer.reset()
            self.get_logger().warn('the clock went backwards; frames re-anchored at '
                                   f'{now * 1e-9:.9f} s', throttle_duration_sec=WARN_PERIOD)
        if due.dropped:
            self.get_logger().warn(
                f'fell {due.dropped + due.count} frames behind, more than max_catch_up_frames '
                f'({sched.max_catch_up}); slipped {due.dropped} frames',
                throttle_duration_sec=WARN_PERIOD)
        self._stats.record_due(due)
        end = self._sim.end_frame
        for n in due.frames:
            if end is not None and n > end:
                self._finish()
                return
            self._run_frame(n)
        if self._fault is None and self._sim.n < sched.next_frame and not self._sim.finished:
            ready = sched.stamp(self._sim.n) + round(max(self._sim.sample_times(), default=0.0)
                                                     * self._h_ns)
            if ready <= now:
                self._advance()
        if self._fault is None:
            self._inputs.prune(sched.stamp(self._sim.n))

    def _lockstep_ready(self, elapsed):
        """Return whether frame ``elapsed`` [ns after the first tick] has its inputs."""
        last = elapsed + round(max(self._sim.sample_times(), default=0.0) * self._h_ns)
        return all(c.ready(c.needed_before(last)) for c in self._counted.values())

    def _lockstep_frame(self, elapsed):
        """Lockstep: publish the frame at ``elapsed`` [ns after the start], compute the next."""
        sched = self._scheduler
        if not sched.started:
            self._anchor(self._follower.start + elapsed, first=not self._ever_started)
        n = sched.next_frame
        sched.next_frame += 1
        self._stats.record_due(Due(n, 1))
        self._run_frame(n)
        if self._fault is None and self._sim.n == n:
            self._advance()
        if self._fault is None:
            self._inputs.prune(sched.stamp(self._sim.n))

    def _lockstep_restart(self):
        """Lockstep: the clock went back; frames and input counts start again there."""
        now = self._follower.start
        self._scheduler.start(now)
        self._inputs.clock_reset(now)
        self._stats.record_due(Due(self._scheduler.next_frame, 0, backward=True))
        for counted in self._counted.values():
            counted.restart()

    def _anchor(self, now, first=False):
        """Anchor the next frame at ``now`` and re-phase the timer (``first``: the first start)."""
        self._scheduler.start(now)
        if self._timer is not None:
            self._timer.reset()
        if first:
            # Samples taken before the clock started (stamped 0 under a
            # simulated clock) count as arriving at the start.
            self._inputs.clock_reset(now)
            self._inputs.start(now)
            self._ever_started = True
        self._stats.restart_window()
        self._window_running = False

    def _advance(self):
        """Compute the next frame from the samples in force at its sample times."""
        sim = self._sim
        t0 = self._scheduler.stamp(sim.n)
        start = time.perf_counter()
        try:
            finite, refused = advance_guarded(sim, self._inputs, t0, self._h_ns, self._good_u,
                                              self._actuators)
        except (ArithmeticError, ValueError) as err:
            self._set_fault(f'the model failed at t = {sim.t:.6g} s: {err}')
            return
        self._stats.record_frame(time.perf_counter() - start)
        self._warn_refused(refused)
        if not finite:
            self._set_fault(f'the state is not finite at t = {sim.t:.6g} s (frame {sim.n}): '
                            + self._format(self._states, sim.x))
            return
        self._good_u = self._inputs.sample(t0)

    def _warn_refused(self, refused):
        """Warn about samples refused because they made a frame's result not finite."""
        for name, value in refused:
            self.get_logger().warn(
                f"input '{name}' sample {value!r} makes the frame's result not finite; "
                f'ignored, the previous sample stays ({self._inputs.rejected[name]} rejected '
                'so far)', throttle_duration_sec=WARN_PERIOD)

    def _run_frame(self, n):
        """Publish frame ``n`` (computing it first if it is not yet)."""
        sim = self._sim
        while self._fault is None and sim.n < n:
            self._advance()
        if self._fault is not None or n % self._params['publish_every']:
            return
        try:
            _, y, dx, refused = outputs_guarded(sim, self._inputs, self._scheduler.stamp(n),
                                                self._good_u, self._actuators)
        except (ArithmeticError, ValueError) as err:
            self._set_fault(f'the model failed at t = {sim.t:.6g} s: {err}')
            return
        self._warn_refused(refused)
        if not all_finite(y, dx):
            self._set_fault(f'the outputs or derivative are not finite at t = {sim.t:.6g} s '
                            f'(frame {n}): ' + self._format(self._outputs, y) + '; '
                            + self._format(self._states, dx))
            return
        stamp = Time(nanoseconds=self._scheduler.stamp(n)).to_msg()
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = list(self._states)
        msg.position = [float(v) for v in sim.x]
        msg.velocity = [float(v) for v in dx]
        values = dict(zip(self._states, sim.x))
        values.update(zip(self._outputs, y))
        for name in self._topics:
            # A value topic nobody reads costs nothing (``state`` always goes out).
            publish_value(self._value_pubs[name], float(values[name]))
        # Last, so that a state message means the whole frame is out (lockstep counts it).
        self._state_pub.publish(msg)

    @staticmethod
    def _format(names, values):
        """Return ``name = value`` pairs as text."""
        return ', '.join(f'{k} = {float(v):g}' for k, v in zip(names, values))

    def _finish(self):
        """Stop at the model's stop time: no more frames until reset (mode ``finished``)."""
        self._finished = True
        self.get_logger().info(
            f'reached the stop time of the model, t = {self._sim.model.stop_time:g} s: the '
            'plant stops advancing (mode finished; reset starts it again)')

    def _set_fault(self, reason):
        """Enter the fault state (logged once)."""
        if self._fault is None:
            self._fault = reason
            self.get_logger().error(f'fault: {reason}; publishing stopped until reset')

    # ---------------------------------------------------------------- services

    def _on_reset(self, request, response):
        """Reset service: initial state, histories cleared, time re-anchored."""
        self._sim.reset()
        self._actuators.reset()       # the faults stay in force, their history goes
        self._fault = None
        self._finished = False
        self._scheduler.restart(0)
        self._stats.restart_window()
        self._window_running = False
        response.success = True
        response.message = f'{self._plant} reset to its initial state'
        if not self._scheduler.paused:
            self._tick()
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request, response):
        """Pause service: true freezes the simulated time, false resumes without catch-up."""
        sched = self._scheduler
        response.success = True
        if request.data:
            response.message = 'already paused' if sched.paused else 'paused'
            sched.pause()
        else:
            response.message = 'resumed' if sched.paused else 'already running'
            if sched.paused:
                sched.paused = False
                if sched.started:
                    self._anchor(self._now())
                self._tick()
        self._stats.restart_window()
        self._window_running = False
        self.get_logger().info(f'{response.message} at simulated t = {self._sim.t:.6g} s')
        return response

    # ------------------------------------------------------------- diagnostics

    def _mode(self):
        """Return the plant's mode."""
        if self._fault is not None:
            return FAULT
        if self._finished:
            return FINISHED
        if self._scheduler.paused:
            return PAUSED
        if not self._scheduler.started:
            return WAITING
        return RUNNING

    def _last_frame(self):
        """Return the index of the last frame published (run), 0 before the first."""
        last = max(self._scheduler.next_frame - 1, 0)
        end = self._sim.end_frame
        return last if end is None else min(last, end)

    def health(self):
        """
        Return ``(level, message, values)``: the current diagnostics, ROS-free.

        Closes the monitoring window (as a diagnostics message does).
        """
        now = self._now()
        sched, stats, inputs = self._scheduler, self._stats, self._inputs
        mode = self._mode()
        position = sched.progress(now) * self._h
        window = stats.close_window(now * 1e-9, position)
        window_running = self._window_running
        self._window_running = mode == RUNNING
        stale, failsafe = [], inputs.failsafe
        stale_names = {name for name in self._input_names if inputs.stale(name, now)}
        for i, name in enumerate(self._input_names):
            if name in stale_names:
                age = inputs.age(name, now)
                stale.append(f"input '{name}' stale: " + (
                    'no sample yet' if age is None else f'last sample {age:.3g} s ago')
                    + f" (input_timeout {self._params['input_timeout']:g} s), using its "
                    f'failsafe value {failsafe[i]:g}')
        for name in sorted(stale_names - self._stale):
            self.get_logger().warn(f"input '{name}' is stale; using its failsafe value")
        for name in sorted(self._stale - stale_names):
            self.get_logger().info(f"input '{name}' is fresh again")
        self._stale = stale_names
        with np.errstate(all='ignore'):
            notes = [] if self._fault else list(self._sim.model.health(self._sim.x))
        injected = [f"actuator fault on input '{f.name}': {f.describe()}"
                    for f in self._actuators.active()]
        level, message = assess(mode, self._fault, stale, window, window_running, notes,
                                injected)
        lateness = stats.lateness() or (None, None, None)
        compute = stats.compute() or (None, None)
        r = self._report
        k = PlantKeys
        values = [
            (k.PLANT, self._plant), (k.MODE, mode),
            (k.SIMULATED_TIME, self._last_frame() * self._h),
            (k.INTEGRATOR, self._params['integrator']),
            (k.INPUT_POLICY, self._params['input_policy']),
            (k.STEP_SIZE, self._h), (k.MAX_STABLE_STEP, float(r.max_step)),
            (k.STABILITY_MARGIN, float(r.margin)),
            (k.ROOT_ERROR, self._accuracy.root_error),
            (k.FRAMES_RUN, stats.frames), (k.LATE_CALLBACKS, stats.late_callbacks),
            (k.CATCH_UP_FRAMES, stats.catch_up_frames), (k.SLIPS, stats.slips),
            (k.SLIPPED_FRAMES, stats.dropped_frames),
            (k.CLOCK_JUMPS_BACK, stats.backward_jumps),
            (k.LATENESS_P50, lateness[0]), (k.LATENESS_P99, lateness[1]),
            (k.LATENESS_MAX, lateness[2]),
            (k.COMPUTE_MEAN, compute[0]), (k.COMPUTE_MAX, compute[1]),
            (k.REAL_TIME_FACTOR, window.real_time_factor),
        ]
        for name in self._input_names:
            values += [(input_key(k.INPUT_AGE, name), inputs.age(name, now)),
                       (input_key(k.INPUT_STALE, name), inputs.stale(name, now)),
                       (input_key(k.INPUT_REJECTED, name), inputs.rejected[name]),
                       (input_key(k.INPUT_ACCEPTED, name), inputs.accepted[name])]
        values += [(input_key(k.ACTUATOR_FAULT, f.name), f.describe())
                   for f in self._actuators.faults]
        values += [(k.MODEL_HEALTH, '; '.join(notes) or 'ok'), (k.FAULT, self._fault or '')]
        return level, message, values

    def _publish_diagnostics(self):
        """Diagnostics timer: publish the health as a DiagnosticArray."""
        self._status_pub.publish(*self.health())


def _entry_point(plant):
    """Return the console-script function ``main_<plant>`` of ``plant``."""
    def main(args=None):
        return run_node(lambda: PlantNode(plant), args)
    main.__name__ = main.__qualname__ = f'main_{plant}'
    main.__doc__ = f'Run the ``{plant}`` plant node; return the exit status.'
    return main


# One ``main_<plant>`` per registered plant: the console scripts ``<plant>_plant``.
globals().update({f'main_{plant}': _entry_point(plant) for plant in MODELS})

__all__ = ['PlantNode'] + [f'main_{plant}' for plant in MODELS]
