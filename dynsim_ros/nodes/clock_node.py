"""
The ``clock`` node: simulated time on ``/clock``, paced or in lockstep.

Parameters: :data:`dynsim_ros.settings.clock.CLOCK_PARAMETERS`; the
arithmetic is :mod:`dynsim_ros.runtime.clock`; the user manual is
``doc/clock.md``.  The node's own timers run on the steady clock, so it
refuses ``use_sim_time``.
"""

import time

from dynsim_ros.nodes.common import (
    ParameterBinding, refuse_unknown_overrides, run_node, StartupError)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import DurableSubscription, LOCKSTEP_QOS
from dynsim_ros.runtime.clock import Lockstep, NS, Pacer, parse_streams, to_ns
from dynsim_ros.runtime.diagnostics import CLOCK, ClockKeys, input_key, OK, WARN
from dynsim_ros.settings.clock import CLOCK_PARAMETERS
from dynsim_ros.settings.params import ParameterError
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
        self._book = Lockstep(streams, self._step)
        self._pacer = Pacer(self._step, values['real_time_factor'])
        self.next_tick = 0
        self.paused = values['start_paused']
        self._budget = 0
        self._step_futures = []
        self._late = 0
        self._waiting_since = None
        self._subs = {}
        self._window = (time.monotonic_ns(), 0)
        self._achieved = None
        # Transient-local: a lockstep node whose subscription matches late still
        # gets the first ticks (rclpy's own best-effort one is compatible).
        self._pub = self.create_publisher(Clock, '/clock', LOCKSTEP_QOS)
        self._status_pub = StatusPublisher(self, CLOCK)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_service(Trigger, '~/step', self._on_step)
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

    # ------------------------------------------------------------- parameters

    @staticmethod
    def _check(values):
        """Refuse participants that are not streams."""
        parse_streams(values['participants'])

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
        if self._budget > 0:
            self._budget -= 1
            if self._budget == 0:
                futures, self._step_futures = self._step_futures, []
                for future in futures:
                    future.set_result(True)

    def _repeat(self):
        """Publish the last tick again (same time: no node sees a new instant)."""
        msg = Clock()
        msg.clock = Time(nanoseconds=self.time_of(self.next_tick - 1)).to_msg()
        self._pub.publish(msg)

    def _may_publish(self):
        """Return whether a tick may go out now (running, or a step in progress)."""
        return not self.paused or self._budget > 0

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

    # --------------------------------------------------------------- services

    def _on_pause(self, request, response):
        """Pause (true) or resume (false) the ticks."""
        was = self.paused
        self.paused = bool(request.data)
        if not self.paused:
            self._pacer.anchor = None
        response.success = True
        response.message = (('already ' if was == self.paused else '')
                            + ('paused' if self.paused else 'running')
                            + f' at {self.time_of(self.next_tick) / NS:.9g} s (next tick)')
        self.get_logger().info(response.message)
        if self._lockstep:
            self._advance()
        return response

    async def _on_step(self, request, response):
        """While paused, publish ``step_frames`` ticks; answer once they are out."""
        if not self.paused:
            response.success = False
            response.message = 'not paused: call ~/pause with true first'
            return response
        frames = self._params['step_frames']
        future = Future()
        self._step_futures.append(future)
        self._budget += frames
        first = self.next_tick
        if self._lockstep:
            self._advance()
        else:
            self._pace()
        await future
        response.success = True
        response.message = (f'stepped {frames} tick(s): {self.time_of(first) / NS:.9g} s to '
                            f'{self.time_of(self.next_tick - 1) / NS:.9g} s')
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
