"""
The arithmetic of the ``clock`` node and of lockstep, without ROS.

Every time is an integer of nanoseconds, as ROS keeps time, so a long run
accumulates no rounding.  Tick ``k`` of the clock is the simulated time
``start + k * step``.

- :class:`Pacer`: the wall deadline of each tick at a real-time factor that
  may change at run time; a change takes effect from the next tick on, the
  simulated time never jumps.
- :class:`Stream`: a topic that carries one message per instant
  ``offset + k * period`` after the start (``TOPIC:PERIOD[:OFFSET]``, seconds);
  the ``k``-th message received belongs to instant ``k``, so a receiver that
  gets one writer's messages in order knows each one's instant by counting.
- :class:`Lockstep`: the clock's book of participants: which one still owes
  messages for tick ``k``, who was last to finish, waits and timeouts.
- :class:`CountedInput` and :class:`TickQueue`: the receiving side of a
  node in lockstep: the sample an instant uses, and the node's own
  instants that are due and not yet done.
"""

from collections import deque
from dataclasses import dataclass
import math
import re

#: Nanoseconds per second.
NS = 1_000_000_000

_TOPIC = re.compile(r'^[~/A-Za-z_][A-Za-z0-9_/~{}]*$')


def to_ns(seconds):
    """Return ``seconds`` as whole nanoseconds."""
    return int(round(float(seconds) * NS))


@dataclass(frozen=True)
class Stream:
    """
    A topic with one message per instant ``offset + k * period`` after the start.

    Attributes
    ----------
    topic : str
        The topic name (as the receiving node resolves it).
    period, offset : int
        Sample period (> 0) and first instant after the start (>= 0) [ns].

    """

    topic: str
    period: int
    offset: int = 0

    @property
    def spec(self):
        """Return the stream as ``TOPIC:PERIOD[:OFFSET]`` text (seconds)."""
        text = f'{self.topic}:{self.period / NS:g}'
        return text + (f':{self.offset / NS:g}' if self.offset else '')

    def instant(self, k):
        """Return the instant of message ``k`` [ns after the start]."""
        return self.offset + k * self.period

    def due(self, elapsed):
        """Return how many instants lie at or before ``elapsed`` [ns after the start]."""
        if elapsed < self.offset:
            return 0
        return (elapsed - self.offset) // self.period + 1

    def before(self, elapsed):
        """Return how many instants lie strictly before ``elapsed`` [ns after the start]."""
        return self.due(elapsed - 1)

    def is_due(self, elapsed):
        """Return whether ``elapsed`` [ns after the start] is one of the instants."""
        return elapsed >= self.offset and (elapsed - self.offset) % self.period == 0


def parse_stream(text, name='participants'):
    """
    Return the :class:`Stream` of one ``TOPIC:PERIOD[:OFFSET]`` text (seconds).

    Raises
    ------
    ValueError
        Naming the parameter ``name``, the text and the form allowed.

    """
    allowed = ('TOPIC:PERIOD[:OFFSET], a ROS topic name, a period > 0 and an offset '
               '>= 0 in seconds (e.g. /tank/command:0.1)')
    parts = str(text).split(':')
    problem = len(parts) not in (2, 3) or not _TOPIC.match(parts[0])
    numbers = []
    if not problem:
        try:
            numbers = [float(p) for p in parts[1:]]
        except ValueError:
            problem = True
    if not problem and (not all(math.isfinite(v) for v in numbers) or numbers[0] <= 0.0
                        or (len(numbers) > 1 and numbers[1] < 0.0)):
        problem = True
    period = to_ns(numbers[0]) if numbers and not problem else 0
    if problem or period <= 0:
        raise ValueError(f"parameter '{name}' entry {text!r} is not allowed: {allowed}")
    offset = to_ns(numbers[1]) if len(numbers) > 1 else 0
    return Stream(parts[0], period, offset)


def parse_streams(texts, name='participants'):
    """Return the streams of a list of texts; a topic may appear once only."""
    streams = [parse_stream(t, name) for t in texts]
    topics = [s.topic for s in streams]
    for topic in topics:
        if topics.count(topic) > 1:
            raise ValueError(f"parameter '{name}' names the topic '{topic}' more than once")
    return streams


class Pacer:
    """
    Wall-clock deadlines of the ticks at a real-time factor.

    Tick ``k`` is due at ``wall0 + (k - k0) * step / rtf`` where ``(k0,
    wall0)`` is the last anchor; :meth:`set_rate` re-anchors at the next
    tick, so the next tick keeps the deadline it had and only the later
    ticks follow the new rate.

    Parameters
    ----------
    step : int
        Simulated time per tick [ns].
    rate : float
        Real-time factor (simulated seconds per wall second), > 0.

    """

    def __init__(self, step, rate=1.0):
        if step <= 0:
            raise ValueError(f'step = {step!r} ns is not allowed: > 0')
        self.step = int(step)
        self.rate = self._positive(rate)
        self.anchor = None

    @staticmethod
    def _positive(rate):
        """Return ``rate`` as a float if it is finite and > 0, else raise."""
        rate = float(rate)
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f'real_time_factor {rate!r} is not allowed: a number > 0')
        return rate

    def start(self, tick, wall):
        """Make tick ``tick`` due at wall time ``wall`` [ns]."""
        self.anchor = (int(tick), int(wall))

    def deadline(self, tick):
        """Return the wall time [ns] tick ``tick`` is due at."""
        k0, wall0 = self.anchor
        return wall0 + round((tick - k0) * self.step / self.rate)

    def set_rate(self, rate, next_tick):
        """Change the real-time factor from the tick after ``next_tick`` on (no time jump)."""
        rate = self._positive(rate)
        if self.anchor is not None:
            self.anchor = (int(next_tick), self.deadline(next_tick))
        self.rate = rate

    def interval(self):
        """Return the wall time between two ticks [ns] at the current rate."""
        return max(1, round(self.step / self.rate))


class Lockstep:
    """
    Which participant owes what for a tick, and how long the clock waited.

    Parameters
    ----------
    streams : sequence of Stream
        The participants: each must publish one message on its topic per
        instant of its stream, the instants counted from the clock's start.
    step : int
        The clock's tick [ns].

    """

    def __init__(self, streams, step):
        self.streams = {s.topic: s for s in streams}
        self.step = int(step)
        self.counts = dict.fromkeys(self.streams, 0)
        self.credit = dict.fromkeys(self.streams, 0)
        self.waits = dict.fromkeys(self.streams, 0)
        self.timeouts = dict.fromkeys(self.streams, 0)

    def received(self, topic):
        """Count one message on a participant's topic."""
        self.counts[topic] += 1

    def owed(self, tick):
        """Return ``{topic: messages still missing}`` for everything due by tick ``tick``."""
        elapsed = tick * self.step
        out = {}
        for topic, stream in self.streams.items():
            missing = stream.due(elapsed) - self.counts[topic] - self.credit[topic]
            if missing > 0:
                out[topic] = missing
        return out

    def complete(self, tick):
        """Return whether every participant has published everything due by tick ``tick``."""
        return not self.owed(tick)

    def note_wait(self, owed):
        """Count a wait for each participant in ``owed`` (the ones a tick waited for last)."""
        for topic in owed:
            self.waits[topic] += 1

    def timed_out(self, owed):
        """Count a timeout for each participant in ``owed``."""
        for topic in owed:
            self.timeouts[topic] += 1

    def skip(self, owed):
        """Treat the messages in ``owed`` as delivered (the timeout action ``skip``)."""
        for topic, missing in owed.items():
            self.credit[topic] += missing

    def restart(self):
        """Forget every count (the clock starts again from its start time)."""
        for table in (self.counts, self.credit):
            for topic in table:
                table[topic] = 0


class CountedInput:
    """
    One input of a node in lockstep: its ``k``-th message belongs to instant ``k``.

    Parameters
    ----------
    stream : Stream
        The producer's instants.

    """

    def __init__(self, stream):
        self.stream = stream
        self.values = []

    @property
    def count(self):
        """Return how many messages have arrived."""
        return len(self.values)

    def add(self, value):
        """Take the next message; return its instant [ns after the start]."""
        self.values.append(value)
        return self.stream.instant(len(self.values) - 1)

    def needed_before(self, elapsed):
        """Return how many messages an instant ``elapsed`` uses: those made strictly before."""
        return self.stream.before(elapsed)

    def ready(self, needed):
        """Return whether ``needed`` messages have arrived."""
        return self.count >= needed

    def restart(self):
        """Forget every message (the clock started again)."""
        self.values.clear()


class TickQueue:
    """
    A node's own instants under a lockstep clock, done in order.

    The first clock reading is the start; every clock reading makes the
    node's instants up to it due, and :meth:`pending` lists those not yet
    done.  A reading earlier than the last one restarts from there.

    Parameters
    ----------
    period : int
        The node's sample period [ns].
    offset : int
        Its first instant after the start [ns].

    """

    def __init__(self, period, offset=0):
        self.stream = Stream('', int(period), int(offset))
        self.start = None
        self.last = None
        self.done = 0
        self.restarts = 0
        self._queue = deque()

    def clock(self, now):
        """
        Take one clock reading [ns]; return True when it went backwards (restart).

        The node's instants at or before ``now`` join the queue.
        """
        now = int(now)
        backward = self.last is not None and now < self.last
        if self.start is None or backward:
            if backward:
                self.restarts += 1
            self.start = now
            self.done = 0
            self._queue.clear()
        self.last = now
        due = self.stream.due(now - self.start)
        queued = self.done + len(self._queue)
        for k in range(queued, due):
            self._queue.append(self.stream.instant(k))
        return backward

    def pending(self):
        """Return the next due instant not yet done [ns after the start], or None."""
        return self._queue[0] if self._queue else None

    def finish(self):
        """Mark the first pending instant done."""
        self._queue.popleft()
        self.done += 1
