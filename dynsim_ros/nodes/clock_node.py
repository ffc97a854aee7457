"""
The ``clock`` node: simulated time on ``/clock``, paced or in lockstep.

Parameters: :data:`dynsim_ros.settings.clock.CLOCK_PARAMETERS`; the
arithmetic is :mod:`dynsim_ros.runtime.clock`; the user manual is
``doc/clock.md``.  The node's own timers run on the steady clock, so it
refuses ``use_sim_time``.  Pausing, stepping and resetting are methods of
:class:`ClockNode` that ``~/pause`` and ``~/step`` and the standard
simulation services (:mod:`dynsim_ros.nodes.simulation_api`) share.
"""

import time

from dynsim_ros.nodes.common import (
    ParameterBinding, refuse_unknown_overrides, run_node, StartupError)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import DurableSubscription, LOCKSTEP_QOS
from dynsim_ros.nodes.service_calls import RESEND_PERIOD
from dynsim_ros.nodes.simulation_api import MISSING, SimulationApi
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.clock import (
    check_plants, Lockstep, NS, Pacer, parse_plants, parse_streams, state_of, StepRequest,
    Steps, to_ns)
from dynsim_ros.runtime.diagnostics import CLOCK, ClockKeys, input_key, OK, WARN
from dynsim_ros.settings.clock import CLOCK_PARAMETERS
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

#: Most ticks one paced wake-up publishes before the clock slips (re-anchors).
MAX_CATCH_UP = 100

#: Wall period of the lockstep clock's discovery and timeout checks [s].
POLL_PERIOD = 0.01

#: Most ticks one lockstep check publishes (ticks that owe nothing go out at once).
LOCKSTEP_BURST = 1000


def _message_type(name):
    """Return the message class of a ``pkg/msg/Type`` name, or None."""
    parts = name.split('/')
    if len(parts) != 3:
        return None
    try:
        module = __import__(f'{parts[0]}.{parts[1]}', fromlist=[parts[2]])
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        return None


class ClockNode(Node):
    """
    Publish ``rosgraph_msgs/msg/Clock`` ticks, paced against wall time or in lockstep.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node`; the node name is ``clock``.

    Raises
    ------
    dynsim_ros.nodes.common.StartupError
        For a parameter value that is not allowed.

    """

    def __init__(self, **kwargs):
        super().__init__('clock', **kwargs)
        self._params = ParameterBinding(self, CLOCK_PARAMETERS, check=self._check,
                                        on_change=self._on_change)
        refuse_unknown_overrides(self, 'the clock node')
        if self.get_parameter('use_sim_time').value:
            raise StartupError(str(ParameterError(
                'use_sim_time', True, 'false: the clock node publishes /clock itself')))
        values = self._params.values
        self._step = to_ns(values['step_size'])
        self._start = to_ns(values['start_time'])
        self._lockstep = values['mode'] == 'lockstep'
        self._lead = values['lockstep_lead']
        streams = parse_streams(values['participants'])
        self.plants = parse_plants(values['plants'], values['scenario'])
        self._book = Lockstep(streams, self._step)
        self._pacer = Pacer(self._step, values['real_time_factor'])
        self.next_tick = 0
        self.paused = values['start_paused']
        self._steps = Steps()
        self._resetting = False
        self._late = 0
        self._waiting_since = None
        self._subs = {}
        self._window = (time.monotonic_ns(), 0)
        self._achieved = None
        # Transient-local: a lockstep node whose subscription matches late still
        # gets the first ticks (rclpy's own best-effort one is compatible).
        self._pub = self.create_publisher(Clock, '/clock', LOCKSTEP_QOS)
        self._status_pub = StatusPublisher(self, CLOCK)
        # Callbacks that wait (for ticks, for the plants' answers) are coroutines in a
        # reentrant group: while one waits, the ticks' own callbacks (the default,
        # mutually exclusive group) keep running on the single-threaded executor.
        self.waiting_group = ReentrantCallbackGroup()
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_service(Trigger, '~/step', self._on_step, callback_group=self.waiting_group)
        self._resets = {plant.name: self.create_client(
            Trigger, plant.resolve(topics.RESET), callback_group=self.waiting_group)
            for plant in self.plants}
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        if self._lockstep:
            self._timer = self.create_timer(POLL_PERIOD, self._poll, clock=steady)
        else:
            self._timer = self.create_timer(self._pacer.interval() / NS, self._pace,
                                            clock=steady)
        self.create_timer(values['diagnostics_period'], self._publish_diagnostics,
                          clock=steady)
        what = ('lockstep with ' + (', '.join(s.spec for s in streams) or 'no participants')
                + (f', leading by up to {self._lead} tick(s)' if self._lead else '')
                if self._lockstep else f"paced at real_time_factor {values['real_time_factor']:g}")
        self.get_logger().info(
            f"clock: step {values['step_size']:g} s from {values['start_time']:g} s, {what}"
            + (', paused' if self.paused else ''))
        if MISSING is None:
            self._api = SimulationApi(self)
        else:
            self._api = None
            self.get_logger().info(
                f'the standard simulation services (~/step_simulation, ~/simulate_steps, '
                f'~/get_simulation_state ...) are off: simulation_interfaces cannot be '
                f'imported ({MISSING}); install ros-jazzy-simulation-interfaces for them')

    # ------------------------------------------------------------- parameters

    @staticmethod
    def _check(values):
        """Refuse participants that are not streams, plants that are not steps' plants."""
        streams = parse_streams(values['participants'])
        plants = parse_plants(values['plants'], values['scenario'])
        if values['mode'] == 'lockstep':
            check_plants(plants, streams, topics.STATE)

    def _on_change(self, changed):
        """Apply a new real-time factor from the next tick on."""
        if 'real_time_factor' in changed:
            self._pacer.set_rate(changed['real_time_factor'], self.next_tick)
            if not self._lockstep:
                self._timer.timer_period_ns = self._pacer.interval()
                self._timer.reset()
            self.get_logger().info(f"real_time_factor {changed['real_time_factor']:g} from "
                                   f'tick {self.next_tick} on')

    # ------------------------------------------------------------------ ticks

    def time_of(self, tick):
        """Return the simulated time of tick ``tick`` [ns]."""
        return self._start + tick * self._step

    def _publish(self):
        """Publish the next tick."""
        msg = Clock()
        msg.clock = Time(nanoseconds=self.time_of(self.next_tick)).to_msg()
        self._pub.publish(msg)
        self.next_tick += 1
        self._steps.published(self.next_tick - 1)
        self._settle()

    def _complete(self, tick):
        """Return whether tick ``tick`` is complete: out, and in lockstep answered in full."""
        return tick < self.next_tick and not (self._lockstep and self._book.owed(tick))

    def _settle(self):
        """Answer the steps (and waits) whose last tick is complete."""
        for request in self._steps.settle(self._complete):
            if not request.future.done():
                request.future.set_result(request)

    def _repeat(self):
        """Publish the last tick again (same time: no node sees a new instant)."""
        msg = Clock()
        msg.clock = Time(nanoseconds=self.time_of(self.next_tick - 1)).to_msg()
        self._pub.publish(msg)

    def _may_publish(self):
        """Return whether a tick may go out now (running, or a step in progress)."""
        return not self._resetting and (not self.paused or self._steps.wanted > 0)

    def _pace(self):
        """Paced timer: publish every tick whose wall deadline has come."""
        if not self._may_publish():
            return
        now = time.monotonic_ns()
        if self._pacer.anchor is None or self.paused:
            self._pacer.start(self.next_tick, now)
        slack = self._pacer.interval() // 2
        burst = 0
        while self._may_publish() and self._pacer.deadline(self.next_tick) <= now + slack:
            if burst == MAX_CATCH_UP:
                if not self.paused:     # a long step goes on at the next wake-up
                    self._late += 1
                self._pacer.start(self.next_tick, now)
                break
            self._publish()
            burst += 1
            if self.paused:
                # A step while paused goes out at once, not paced.
                self._pacer.start(self.next_tick, now)

    def _poll(self):
        """Lockstep timer: subscribe participants as they appear, check timeouts."""
        for topic in self._book.streams:
            if topic not in self._subs:
                self._subscribe(topic)
        self._advance()
        if self._waiting_since is None or not self._may_publish():
            return
        timeout = round(self._params['lockstep_timeout'] * NS)
        now = time.monotonic_ns()
        if now - self._waiting_since < timeout:
            return
        owed = self._owed()
        self._book.timed_out(owed)
        action = self._params['lockstep_on_timeout']
        self.get_logger().warning(
            f'tick {self.next_tick} ({self.time_of(self.next_tick) / NS:.9g} s) waited '
            f"{self._params['lockstep_timeout']:g} s for "
            + ', '.join(f'{t} ({n} message(s) due)' for t, n in owed.items())
            + (': skipping them' if action == 'skip' else ': still waiting'))
        self._waiting_since = now
        if action == 'skip':
            self._book.skip(owed)
            self._advance()
        elif self.next_tick:
            # Again the last tick, for a participant that joined after it went out.
            self._repeat()

    def _subscribe(self, topic):
        """Subscribe a participant's topic once its type is known from the graph."""
        name = self.resolve_topic_name(topic)
        for found, types in self.get_topic_names_and_types():
            if found == name and types:
                cls = _message_type(types[0])
                if cls is None:
                    return
                self._subs[topic] = DurableSubscription(
                    self, cls, topic, lambda _msg, topic=topic: self._on_participant(topic))
                return

    def _owed(self):
        """Return what the participants still owe before the next tick may go out."""
        if self.next_tick == 0:
            return {t: 1 for t in self._book.streams
                    if t not in self._subs or self._subs[t].sub.get_publisher_count() == 0}
        return self._book.owed(self.next_tick - 1 - self._lead)

    def _on_participant(self, topic):
        """Count a participant's message; publish the next tick when nothing is owed."""
        owed = bool(self._owed())
        self._book.received(topic)
        if owed and not self._owed():
            self._book.note_wait([topic])
        self._settle()
        self._advance()

    def _advance(self):
        """Lockstep: publish the next tick once the previous one is complete."""
        for _ in range(LOCKSTEP_BURST):
            if not (self._lockstep and self._may_publish()):
                return
            if self._owed():
                if self._waiting_since is None:
                    self._waiting_since = time.monotonic_ns()
                return
            self._publish()
            self._waiting_since = None

    # ------------------------------------------------ pause, step, reset (one home)

    @property
    def state(self):
        """Return the simulation state: ``stopped``, ``playing`` or ``paused``."""
        return state_of(self.paused, self.next_tick)

    def next_time(self):
        """Return the simulated time of the next tick [s]."""
        return self.time_of(self.next_tick) / NS

    def set_paused(self, paused):
        """Pause (True) or resume (False) the ticks; return what happened (text)."""
        was = self.paused
        self.paused = bool(paused)
        if not self.paused:
            self._pacer.anchor = None
        message = (('already ' if was == self.paused else '')
                   + ('paused' if self.paused else 'running')
                   + f' at {self.next_time():.9g} s (next tick)')
        self.get_logger().info(message)
        self._go_on()
        return message

    def _go_on(self):
        """Publish what may go out now (after a change of pause or steps)."""
        if self._lockstep:
            self._advance()
        else:
            self._pace()

    def not_steppable(self):
        """Return why a step is refused now (text), or None while paused."""
        if not self.paused:
            return 'not paused: pause first (~/pause true, or ~/set_simulation_state PAUSED)'
        return None

    def step(self, count, on_tick=None):
        """
        Queue a step of ``count`` ticks; return its :class:`StepRequest`.

        Its ``future`` completes once the last of its ticks is out and, in
        lockstep, every participant has published what is due by it (each tick
        waits for the participants as usual).  ``on_tick(request)`` is called
        after each of its ticks.  Steps queued together run one after another.
        """
        request = StepRequest(count, on_tick)
        request.future = Future()
        self._steps.add(request)
        if request.finished:
            request.future.set_result(request)
        self._go_on()
        return request

    def cancel_step(self, request):
        """Stop a step: no more ticks for it; its future completes. Return whether it ran."""
        if request is None or not self._steps.cancel(request):
            return False
        if not request.future.done():
            request.future.set_result(request)
        return True

    def describe(self, request):
        """Return what a finished step did (text)."""
        if request.done == 0:
            return 'stepped 0 ticks'
        last = request.first + request.done - 1
        return (f'stepped {request.done} tick(s): {self.time_of(request.first) / NS:.9g} s to '
                f'{self.time_of(last) / NS:.9g} s'
                + (f' (cancelled, {request.remaining} not stepped)' if request.cancelled else ''))

    async def reset(self, time_too=True, plants=True, paused=None):
        """
        Reset the plants and/or the time; return ``(outcome, message)``.

        The clock holds its ticks while it resets: in lockstep it first waits
        until the participants have published everything due by the last tick
        (so nothing of before is still on its way), then calls every plant's
        ``reset`` service (``plants``) and goes back to ``start_time``
        (``time_too``); then it is paused or running as before (``paused``:
        as given).  ``outcome`` is ``ok``, ``busy`` (a step is in progress or
        another reset) or ``failed`` (the message says which plant or
        participant did not answer within ``reset_timeout``).
        """
        if self._steps.active or self._resetting:
            return 'busy', ('a step is in progress: wait for it (or cancel the '
                            'SimulateSteps goal) before a reset')
        was = self.paused
        after = was if paused is None else bool(paused)
        self._resetting = True
        try:
            problem = None
            timeout = self._params['reset_timeout']
            if self._lockstep and self.next_tick:
                wait = self._steps.wait(self.next_tick - 1)
                wait.future = Future()
                self._settle()
                if not await self._within([wait.future], timeout):
                    self._steps.cancel(wait)
                    owed = self._book.owed(self.next_tick - 1)
                    problem = (f'the participants did not catch up within {timeout:g} s: '
                               + ', '.join(f'{t} ({n} message(s) due)' for t, n in owed.items()))
            if problem is None and plants:
                problem = await self._reset_plants(timeout)
            if problem is not None:
                after = was
                return 'failed', problem + '; the time was not reset'
            if time_too:
                self.next_tick = 0
                self._book.restart()
                self._pacer.anchor = None
                self._waiting_since = None
            what = ' and '.join((['the plants (' + ', '.join(self._resets) + ')']
                                 if plants and self._resets else [])
                                + (['the time'] if time_too else [])) or 'nothing'
            message = f'reset {what}; next tick at {self.next_time():.9g} s'
            self.get_logger().info(message)
            return 'ok', message
        finally:
            self._resetting = False
            self.paused = after
            if not after:
                self._pacer.anchor = None
            self._go_on()

    async def _reset_plants(self, timeout):
        """Call every plant's ``reset`` (again while unanswered); return a problem or None."""
        answers = {}
        deadline = time.monotonic() + timeout
        pending = {}
        while time.monotonic() < deadline:
            for name, client in self._resets.items():
                if name not in answers and client.service_is_ready():
                    pending.setdefault(name, []).append(client.call_async(Trigger.Request()))
            futures = [f for name, fs in pending.items() if name not in answers for f in fs]
            if len(answers) == len(self._resets):
                break
            await self._within(futures, min(RESEND_PERIOD, deadline - time.monotonic()),
                               any_one=True)
            for name, fs in pending.items():
                done = next((f for f in fs if f.done() and f.result() is not None), None)
                if done is not None and name not in answers:
                    answers[name] = done.result()
            if len(answers) == len(self._resets):
                break
        for fs in pending.values():
            for future in fs:
                if not future.done():
                    future.cancel()
        missing = [name for name in self._resets if name not in answers]
        refused = [f'{name}: {a.message}' for name, a in answers.items() if not a.success]
        if missing:
            return (f"no answer from the reset service of {', '.join(missing)} within "
                    f'{timeout:g} s')
        if refused:
            return 'a plant refused its reset: ' + '; '.join(refused)
        return None

    async def _within(self, futures, timeout, any_one=False):
        """Wait until every (``any_one``: one) future is done or ``timeout`` s passed."""
        gate = Future()

        def check(_future=None):
            done = [f.done() for f in futures]
            if not gate.done() and (any(done) if any_one else all(done)):
                gate.set_result(True)
        timer = self.create_timer(max(timeout, 0.001),
                                  lambda: gate.done() or gate.set_result(False),
                                  clock=RclClock(clock_type=ClockType.STEADY_TIME),
                                  callback_group=self.waiting_group)
        for future in futures:
            future.add_done_callback(check)
        check()
        try:
            return await gate
        finally:
            self.destroy_timer(timer)

    # --------------------------------------------------------------- services

    def _on_pause(self, request, response):
        """Pause (true) or resume (false) the ticks."""
        response.success = True
        response.message = self.set_paused(request.data)
        return response

    async def _on_step(self, request, response):
        """While paused, publish ``step_frames`` ticks; answer once they are out."""
        refused = self.not_steppable()
        if refused is not None:
            response.success = False
            response.message = refused
            return response
        done = await self.step(self._params['step_frames']).future
        response.success = True
        response.message = self.describe(done)
        return response

    # ------------------------------------------------------------ diagnostics

    def health(self):
        """Return ``(level, message, values)`` of the clock now (closes the rate window)."""
        now = time.monotonic_ns()
        wall0, tick0 = self._window
        self._window = (now, self.next_tick)
        if now > wall0 and not self.paused:
            self._achieved = (self.next_tick - tick0) * self._step / (now - wall0)
        elif self.paused:
            self._achieved = 0.0
        sim = self.time_of(self.next_tick - 1) if self.next_tick else None
        owed = self._owed() if self._lockstep else {}
        mode = self._params['mode']
        state = 'paused' if self.paused else ('waiting' if owed else 'running')
        k = ClockKeys
        values = {k.MODE: mode, k.STATE: state,
                  k.SIMULATED_TIME: None if sim is None else sim / NS,
                  k.TICKS_PUBLISHED: self.next_tick,
                  k.REAL_TIME_FACTOR: self._params['real_time_factor'],
                  k.REAL_TIME_FACTOR_ACHIEVED: self._achieved,
                  k.CATCH_UP_SLIPS: self._late}
        level, message = OK, f'{mode}, {state}'
        for topic in self._book.streams:
            values[input_key(k.LOCKSTEP_WAITS, topic)] = self._book.waits[topic]
            values[input_key(k.LOCKSTEP_TIMEOUTS, topic)] = self._book.timeouts[topic]
            values[input_key(k.MESSAGES, topic)] = self._book.counts[topic]
        if any(self._book.timeouts.values()):
            level = WARN
            message += '; timeouts: ' + ', '.join(
                f'{t} {n}' for t, n in self._book.timeouts.items() if n)
        if owed:
            message += '; waiting for ' + ', '.join(owed)
        return level, message, values

    def _publish_diagnostics(self):
        """Diagnostics timer."""
        self._status_pub.publish(*self.health())


def main(args=None):
    """Run the ``clock`` node; return the exit status."""
    return run_node(ClockNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
