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
- :class:`Steps`: the step requests of a paused clock (``~/step``, the
  standard's ``StepSimulation`` and ``SimulateSteps``), done in order.
- :class:`Plant` and :func:`parse_plants`: the plants of a run (the clock's
  ``plants`` parameter, ``NODE:MODEL``) as the standard's entities, and
  :func:`select` to filter them; :func:`transition`: the simulation states
  (stopped, playing, paused) and which changes the standard allows.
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


def stamp_ns(stamp):
    """Return a ``builtin_interfaces/Time`` (anything with ``sec``, ``nanosec``) in ns."""
    return stamp.sec * NS + stamp.nanosec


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


class StepRequest:
    """
    One step of a paused clock: ``count`` ticks, done in order after earlier steps.

    Attributes
    ----------
    count : int
        Ticks asked for.
    done : int
        Ticks published for it so far.
    first, last : int or None
        The clock's index of its first and last tick, once published.
    finished : bool
        Whether it is over (every tick out and complete, or cancelled).
    cancelled : bool
        Whether it was cancelled before all its ticks went out.

    """

    def __init__(self, count, on_tick=None):
        self.count = int(count)
        self.on_tick = on_tick
        self.done = 0
        self.first = self.last = None
        self.finished = self.count == 0
        self.cancelled = False

    @property
    def remaining(self):
        """Return the ticks still to publish."""
        return self.count - self.done


class Steps:
    """
    The step requests of a clock, in order: each published tick counts for the first.

    A request is finished once its last tick is out and ``complete(tick)``
    says that tick is complete (lockstep: every participant has published
    what is due by it; paced: at once).  A cancelled request publishes no
    more ticks.
    """

    def __init__(self):
        self._queue = deque()
        self._out = []

    def add(self, request):
        """Queue a :class:`StepRequest`; return it."""
        if not request.finished:
            self._queue.append(request)
        return request

    @property
    def wanted(self):
        """Return the ticks the queued requests still want published."""
        return sum(r.remaining for r in self._queue)

    @property
    def active(self):
        """Return whether a request is not finished."""
        return bool(self._queue or self._out)

    def published(self, tick):
        """Count tick ``tick`` for the first request that still wants ticks."""
        for request in self._queue:
            if request.remaining > 0:
                request.done += 1
                if request.done == 1:
                    request.first = tick
                if request.on_tick is not None:
                    request.on_tick(request)
                if request.remaining == 0:
                    request.last = tick
                    self._queue.remove(request)
                    self._out.append(request)
                return

    def settle(self, complete):
        """Finish every request whose last tick is complete; return those finished."""
        finished = [r for r in self._out if complete(r.last)]
        for request in finished:
            request.finished = True
            self._out.remove(request)
        return finished

    def wait(self, tick):
        """Return a request of no ticks that finishes once tick ``tick`` is complete."""
        request = StepRequest(0)
        request.finished = False
        request.last = tick
        self._out.append(request)
        return request

    def cancel(self, request):
        """Cancel a request: no more ticks for it; return whether it was still queued."""
        if request in self._queue:
            self._queue.remove(request)
        elif request in self._out:
            self._out.remove(request)
        else:
            return False
        request.cancelled = request.remaining > 0
        request.finished = True
        return True


#: The simulation states of the standard this clock can be in, and the ones it refuses.
STOPPED, PLAYING, PAUSED = 'stopped', 'playing', 'paused'


def state_of(paused, next_tick):
    """Return the simulation state: stopped = paused with no tick since the (re)start."""
    if not paused:
        return PLAYING
    return STOPPED if next_tick == 0 else PAUSED


def transition(current, target):
    """
    Return ``(outcome, message)`` of a change of simulation state.

    ``outcome`` is ``'ok'``, ``'already'`` (the clock is in that state) or
    ``'incorrect'`` (the standard's forbidden change: pausing a stopped
    simulation, which would be a stopped one still).  ``target`` is one of
    :data:`STOPPED`, :data:`PLAYING`, :data:`PAUSED`.
    """
    if current == target:
        return 'already', f'already {target}'
    if current == STOPPED and target == PAUSED:
        return 'incorrect', ('stopped -> paused is not a transition: a stopped simulation '
                             'is paused at its start already; play it or step it')
    return 'ok', f'{current} -> {target}'


_PLANT = re.compile(r'^(/[A-Za-z_][A-Za-z0-9_]*)+:[A-Za-z_][A-Za-z0-9_]*$')


@dataclass(frozen=True)
class Plant:
    """
    A plant of the run, as the standard's entity.

    Attributes
    ----------
    name : str
        Its fully qualified node name (the entity's name), e.g. ``/tank/tank``.
    model : str
        Its plant model, e.g. ``tank``.
    scenario : str
        The scenario of the run ('' when none is named).

    """

    name: str
    model: str
    scenario: str = ''

    @property
    def namespace(self):
        """Return the namespace of the node, '/' at the root."""
        return self.name.rsplit('/', 1)[0] or '/'

    def resolve(self, relative):
        """Return a name relative to the plant's namespace (its topics and services)."""
        return self.namespace.rstrip('/') + '/' + relative

    @property
    def tags(self):
        """Return the entity's tags: ``model:MODEL`` and, with a scenario, ``scenario:NAME``."""
        return (f'model:{self.model}',) + ((f'scenario:{self.scenario}',)
                                           if self.scenario else ())

    @property
    def spec(self):
        """Return the plant as ``NODE:MODEL`` text."""
        return f'{self.name}:{self.model}'


def parse_plants(texts, scenario='', name='plants'):
    """
    Return the :class:`Plant` of each ``NODE:MODEL`` text (a node may appear once).

    Raises
    ------
    ValueError
        Naming the parameter ``name``, the entry and the form allowed.

    """
    plants = []
    for text in texts:
        if not _PLANT.match(str(text)):
            raise ValueError(
                f"parameter '{name}' entry {text!r} is not allowed: NODE:MODEL, the plant "
                "node's fully qualified name and its plant model (e.g. /tank/tank:tank)")
        node, model = str(text).rsplit(':', 1)
        if any(p.name == node for p in plants):
            raise ValueError(f"parameter '{name}' names the node '{node}' more than once")
        plants.append(Plant(node, model, scenario))
    return plants


def check_plants(plants, streams, state_topic, name='plants'):
    """
    Raise ValueError unless the plants and the lockstep participants agree.

    Each participant ending in ``/state_topic`` must be a listed plant's, so
    that every plant the clock counts is one it resets and lists.  A listed
    plant need not be a participant: with an external controller the clock
    counts the deliveries to that node instead of the plant's ``state``
    (doc/clock.md), and the plant still follows ``/clock``.  Nothing to check
    without plants.
    """
    if not plants:
        return
    ours = {p.resolve(state_topic) for p in plants}
    for topic in sorted({s.topic for s in streams}):
        if topic.endswith('/' + state_topic) and topic not in ours:
            raise ValueError(
                f"parameter 'participants' entry '{topic}' is a plant's {state_topic} but no "
                f"plant of '{name}' publishes it")


def select(plants, pattern='', tags=(), match_all=False):
    """
    Return the plants whose name matches ``pattern`` and whose tags match ``tags``.

    ``pattern`` is a regular expression searched in the name (as POSIX
    ``regexec`` does: anywhere unless anchored; empty: every name);
    ``tags`` match when any (``match_all``: every) tag is the plant's
    (empty: no tag filter).

    Raises
    ------
    ValueError
        When ``pattern`` is not a regular expression.

    """
    try:
        regex = re.compile(pattern)
    except re.error as err:
        raise ValueError(f'filter {pattern!r} is not a regular expression: {err}') from None
    wanted = set(tags)
    test = wanted.issubset if match_all else (lambda own: bool(wanted & own))
    return [p for p in plants if regex.search(p.name) and (not wanted or test(set(p.tags)))]
