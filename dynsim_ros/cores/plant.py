"""
The plant core: one plant's whole behaviour between clock readings, without ROS.

A :class:`PlantCore` is built from a checked plant setup
(:func:`plant_setup`) and the plant node's values.  It owns the
simulation, the frame scheduler, the input stream (ranges, failsafe values,
staleness), the actuator faults, the plant's :class:`PlantMode`, the timing
statistics and the health values.  It is driven by plain calls with clock
readings in integer nanoseconds:

- :meth:`PlantCore.wake`: a timer or ``/clock`` wake-up at ``now`` runs
  every frame due (catch-up, slip, a clock going back, the stop time);
- :meth:`PlantCore.step`: exactly the next frame (a lockstep instant, the
  offline loop's frame);
- :meth:`PlantCore.offer`: an input sample that arrived at a time;
- :meth:`PlantCore.set_paused`, :meth:`PlantCore.reset`,
  :meth:`PlantCore.change`, :meth:`PlantCore.configure_faults`: the
  services and parameter changes;
- :meth:`PlantCore.health`: the diagnostics.

What a frame publishes comes back as :class:`Frame` objects, in order.
Messages for the log go to the ``log(level, text, kind)`` callable the
core is given (``kind`` names a repeated warning, to throttle).  The plant
node (:mod:`dynsim_ros.nodes.plant_node`) and ``loop --offline``
(:mod:`dynsim_ros.loop.offline`) drive the same core, so they cannot drift.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
import time
from typing import Any, Protocol, TYPE_CHECKING, TypeAlias

from dynsim_ros.faults.actuator import ActuatorFaults
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime.clock import to_ns
from dynsim_ros.runtime.diagnostics import input_key, NOT_AVAILABLE, PlantKeys
from dynsim_ros.runtime.frame_guard import advance_guarded, all_finite, outputs_guarded
from dynsim_ros.runtime.input_stream import InputStream
from dynsim_ros.runtime.plant_health import (
    assess, FAULT, FINISHED, PAUSED, RUNNING, WAITING)
from dynsim_ros.runtime.scheduling import Due, FrameScheduler
from dynsim_ros.runtime.timing_stats import TimingStats
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.plant_setup import setup_plant, UNSTABLE_NOTE
import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # imported for the annotations only
    from dynsim_ros.models.base import Model
    from dynsim_ros.runtime.timing_stats import Window
    from dynsim_ros.settings.plant_setup import PlantSetup

#: A model's ``(state, input, output)`` names.
Names: TypeAlias = tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]

#: The lockstep parameters (settings/clock.py), which the plant setup does not take.
LOCKSTEP_NAMES = frozenset(p.name for p in LOCKSTEP_PARAMETERS)


def model_names(model: Model) -> Names:
    """Return the model's ``(state, input, output)`` names."""
    return tuple(model.state_names), tuple(model.input_names), tuple(model.output_names)


def plant_setup(plant: str, values: Mapping[str, Any],
                names: Sequence[Sequence[str]] | None = None) -> PlantSetup:
    """
    Return the :class:`~dynsim_ros.settings.plant_setup.PlantSetup` of node ``values``.

    The lockstep parameters among ``values`` are left out.  With ``names``
    (the ``(state, input, output)`` names at start) a setup with other
    names is refused: they fix the topics.

    Raises
    ------
    ValueError
        For a combination that cannot run (see
        :func:`~dynsim_ros.settings.plant_setup.setup_plant`), or other names.

    """
    setup = setup_plant(plant, {k: v for k, v in values.items() if k not in LOCKSTEP_NAMES})
    given = model_names(setup.model)
    if names is not None and given != tuple(names):
        raise ParameterError('names', [list(n) for n in given],
                             'the same state, input and output names as at start '
                             '(they fix the topics); restart the node to change them')
    return setup


class PlantMode:
    """
    The plant's mode: where it is in its run, and whether a pause is in force.

    The run goes ``waiting`` (for its first clock reading) --start-->
    ``running`` --finish--> ``finished`` (the model's stop time), and from
    anywhere --fail--> ``fault``; reset goes back to ``waiting``.  A pause
    is independent of that and survives a reset.  The reported
    :attr:`state` is, in this order: ``fault``, ``finished``, ``paused``,
    ``waiting for clock``, ``running`` (the names of
    :mod:`dynsim_ros.runtime.plant_health`).  Frames run on wake-ups only
    while :attr:`runs`.
    """

    def __init__(self) -> None:
        self._run: str = WAITING
        self.paused = False
        self.fault: str | None = None
        self._ever_started = False

    @property
    def state(self) -> str:
        """Return the mode as reported."""
        if self._run in (FAULT, FINISHED) or not self.paused:
            return self._run
        return PAUSED

    @property
    def waiting(self) -> bool:
        """Whether the plant waits for its (first or post-reset) start."""
        return self._run == WAITING

    @property
    def runs(self) -> bool:
        """Whether wake-ups run frames: waiting or running, and not paused."""
        return self._run in (WAITING, RUNNING) and not self.paused

    @property
    def failed(self) -> bool:
        """Whether the plant is in its fault state."""
        return self._run == FAULT

    def start(self) -> bool:
        """Go from waiting to running; return whether this is the first start ever."""
        first = not self._ever_started
        self._ever_started = True
        if self._run == WAITING:
            self._run = RUNNING
        return first

    def set_paused(self, paused: bool) -> bool:
        """Put a pause in force (or lift it); return whether one was in force before."""
        before, self.paused = self.paused, bool(paused)
        return before

    def finish(self) -> None:
        """Go from running to finished."""
        if self._run == RUNNING:
            self._run = FINISHED

    def fail(self, reason: str) -> bool:
        """Enter the fault state for ``reason``; return False when already in it."""
        if self._run == FAULT:
            return False
        self._run, self.fault = FAULT, reason
        return True

    def reset(self) -> None:
        """Back to waiting, the fault cleared (a pause stays in force)."""
        self._run, self.fault = WAITING, None


@dataclass(frozen=True)
class Frame:
    """
    What one frame publishes.

    Attributes
    ----------
    index : int
        The frame's index ``n``.
    stamp : int
        Its clock time [ns].
    names : tuple of str
        The state names (a ``JointState``'s ``name``).
    position : list of float
        The states (its ``position``).
    velocity : list of float
        Their derivative (its ``velocity``).
    values : dict
        Value topic -> value: each state and output (an output wins a shared name).

    """

    index: int
    stamp: int
    names: tuple[str, ...]
    position: list[float]
    velocity: list[float]
    values: dict[str, float]


class PlantLog(Protocol):
    """The core's log: ``log(level, text, kind)``, ``kind`` (or None) a repeated warning's."""

    def __call__(self, level: str, text: str, kind: str | None = None, /) -> object:
        """Log ``text`` at ``level`` (``info``, ``warn``, ``error``)."""


def _quiet(level: str, text: str, kind: str | None = None) -> None:
    """Log nothing (the default ``log`` of a core)."""


def _format(names: Iterable[str], values: Iterable[float]) -> str:
    """Return ``name = value`` pairs as text."""
    return ', '.join(f'{k} = {float(v):g}' for k, v in zip(names, values))


def _labelled(model: Model, names: Iterable[str]) -> str:
    """Return ``names`` joined by commas, each with its SI unit, e.g. ``level [m]``."""
    return ', '.join(f'{n} [{model.unit(n)}]' if model.unit(n) else n for n in names)


class PlantCore:
    """
    One plant's behaviour: frames, inputs, faults, mode and health, without ROS.

    Parameters
    ----------
    setup : dynsim_ros.settings.plant_setup.PlantSetup
        The checked plant (:func:`plant_setup`).
    values : mapping
        The node's validated values (``publish_every``, ``input_timeout``,
        ``failsafe_inputs``, ``max_catch_up_frames``, ``integrator``, ...).
    log : callable, optional
        ``log(level, text, kind)``, ``level`` one of ``info``, ``warn``,
        ``error``; ``kind`` (or None) names a repeated warning.

    Attributes
    ----------
    on_rephase : callable or None
        Called when the frames are re-anchored (a node re-phases its timer).

    """

    def __init__(self, setup: PlantSetup, values: Mapping[str, Any],
                 log: PlantLog | None = None) -> None:
        self.plant = setup.plant
        self.values = dict(values)
        self._log: PlantLog = log or _quiet
        self.simulation = setup.simulation
        self.names = model_names(setup.model)
        self.state_names, self.input_names, self.output_names = self.names
        self.value_topics = tuple(dict.fromkeys(self.state_names + self.output_names))
        self.step_size = setup.step_size
        self.period = to_ns(self.step_size)
        self._report, self._accuracy = setup.report, setup.accuracy
        self.scheduler = FrameScheduler(self.period, values['max_catch_up_frames'])
        self.stats = TimingStats(self.step_size)
        self.inputs = InputStream(
            self.input_names, [setup.model.input_range(n) for n in self.input_names],
            values['failsafe_inputs'], to_ns(values['input_timeout']))
        self.actuators = ActuatorFaults(self.input_names)
        self.mode = PlantMode()
        self.on_rephase: Callable[[], object] | None = None
        # The inputs of the last frame with a finite result.
        self._good_u: NDArray[np.float64] = self.inputs.failsafe
        self._window_running = False
        self._stale: set[str] = set()

    # ----------------------------------------------------------- configuration

    def announce(self) -> None:
        """Log what runs, and warn about an allowed unstable step."""
        r, e, model = self._report, self._accuracy.root_error, self.simulation.model
        self._log('info', (
            f"{self.plant} plant: integrator {self.values['integrator']}, input policy "
            f"{self.values['input_policy']}, step {self.step_size:g} s, stability margin "
            f"{r.margin:.3g}, root error {NOT_AVAILABLE if e is None else f'{e:.3g}'}; "
            f'inputs {_labelled(model, self.input_names)}; '
            f'publishing {_labelled(model, self.value_topics)} and state'
            + (f'; {model.summary()}' if model.summary() else '')))
        if not r.stable:
            self._log('warn', r.message + UNSTABLE_NOTE)

    def check(self, values: Mapping[str, Any]) -> None:
        """Raise ValueError for node ``values`` that cannot run (or change the names)."""
        plant_setup(self.plant, values, self.names)

    def change(self, values: Mapping[str, Any], changed: Mapping[str, Any]) -> None:
        """Apply the accepted change ``changed`` of node ``values`` from the next step on."""
        setup = plant_setup(self.plant, values, self.names)
        self.values = dict(values)
        model_changed = bool({p.name for p in self.simulation.model.parameters} & set(changed))
        self.simulation.replace(
            model=setup.model if model_changed else None,
            integrator=setup.integrator if 'integrator' in changed else None,
            policy=setup.policy if 'input_policy' in changed else None)
        if model_changed:
            self.inputs.ranges = tuple(setup.model.input_range(n) for n in self.input_names)
        self._report, self._accuracy = setup.report, setup.accuracy
        self.scheduler.max_catch_up = values['max_catch_up_frames']
        self.inputs.timeout = to_ns(values['input_timeout'])
        self.inputs.failsafe = values['failsafe_inputs']
        self._log('info', 'parameters changed: ' + ', '.join(
            f'{k} = {list(v) if isinstance(v, tuple) else v!r}' for k, v in changed.items()))
        if setup.warning:
            self._log('warn', setup.warning)

    def configure_faults(self, values: Mapping[str, Any], now: int) -> None:
        """Put the actuator faults of ``values`` in force at ``now`` [ns]; log each change."""
        t = now * 1e-9
        for fault, before in self.actuators.configure(values, t):
            if fault.active:
                self._log('warn', f"actuator fault on input '{fault.name}': "
                                  f'{fault.describe()}')
            else:
                self._log('info', f"actuator fault '{before}' on input '{fault.name}' "
                                  f'cleared at t = {t:.6g} s')

    # ------------------------------------------------------------------ inputs

    def offer(self, name: str, value: float, at: int, ordered: bool = True) -> str | None:
        """
        Take a sample of input ``name`` in force from ``at`` [ns] (see InputStream.offer).

        Returns
        -------
        str or None
            Why the sample was ignored (also logged), or None when accepted.

        """
        reason = self.inputs.offer(name, value, at, ordered=ordered)
        if reason is not None:
            self._log('warn', f"input '{name}' sample {reason}; ignored, the previous sample "
                              f'stays ({self.inputs.rejected[name]} rejected so far)',
                      'input rejected')
        return reason

    @property
    def sample_reach(self) -> int:
        """Return how far past a frame's start its inputs are sampled [ns]."""
        return round(max(self.simulation.sample_times(), default=0.0) * self.period)

    # ------------------------------------------------------------------ frames

    @property
    def frame(self) -> int:
        """Return the index of the next frame to publish."""
        return self.scheduler.next_frame

    def wake(self, now: int, sim_time: bool = False) -> list[Frame]:
        """
        Run every frame due at ``now`` [ns]; return the frames to publish.

        ``sim_time``: the clock is simulated (0 means no clock yet, and no
        frame is dropped); otherwise frames beyond ``max_catch_up_frames``
        slip.
        """
        if not self.mode.runs or (now == 0 and sim_time):
            return []
        sched = self.scheduler
        if self.mode.waiting:
            self._start(now)
        due = sched.due(now, slip=not sim_time)
        if due.backward:
            self.inputs.clock_reset(now)
            self._rephase()
            self._log('warn', 'the clock went backwards; frames re-anchored at '
                              f'{now * 1e-9:.9f} s', 'clock back')
        if due.dropped:
            self._log('warn', f'fell {due.dropped + due.count} frames behind, more than '
                              f'max_catch_up_frames ({sched.max_catch_up}); slipped '
                              f'{due.dropped} frames', 'slip')
        self.stats.record_due(due)
        frames: list[Frame] = []
        end = self.simulation.end_frame
        for n in due.frames:
            if end is not None and n > end:
                self._finish()
                return frames
            frames += self._run_frame(n)
        sim = self.simulation
        if not self.mode.failed and sim.n < sched.next_frame and not sim.finished:
            if sched.stamp(sim.n) + self.sample_reach <= now:
                self._advance()
        self._prune()
        return frames

    def advance_to(self, n: int) -> None:
        """
        Compute the frames up to frame ``n`` without publishing any (a started plant).

        Offline, before a change that takes effect at frame ``n`` (a scheduled
        actuator fault): the step into frame ``n`` is made with what was in
        force before it, as the node makes it ahead.
        """
        sim = self.simulation
        while not self.mode.failed and not self.mode.waiting and sim.n < n:
            self._advance()

    def step(self, at: int, ahead: bool = True) -> list[Frame]:
        """
        Run exactly the next frame, at ``at`` [ns] when it is the first; return it if published.

        With ``ahead`` the frame after it is computed at once from the
        samples in force now (lockstep); without, when it is run (offline:
        samples offered in between count).
        """
        if self.mode.failed:
            return []
        sched = self.scheduler
        if self.mode.waiting:
            self._start(at)
        n = sched.next_frame
        sched.next_frame += 1
        self.stats.record_due(Due(n, 1))
        frames = self._run_frame(n)
        if ahead and not self.mode.failed and self.simulation.n == n:
            self._advance()
        self._prune()
        return frames

    def clock_restart(self, now: int) -> None:
        """Go on from ``now`` [ns], where the clock went back to (lockstep)."""
        self.scheduler.start(now)
        self.inputs.clock_reset(now)
        self.stats.record_due(Due(self.scheduler.next_frame, 0, backward=True))

    def _start(self, now: int) -> None:
        """Start running: the next frame is due at ``now`` [ns]."""
        if self.mode.start():
            # Samples taken before the clock started (stamped 0 under a
            # simulated clock) count as arriving at the start.
            self.inputs.clock_reset(now)
            self.inputs.start(now)
        self._anchor(now)

    def _anchor(self, now: int) -> None:
        """Anchor the next frame at ``now`` [ns]; a new monitoring window."""
        self.scheduler.start(now)
        self._rephase()
        self._restart_window()

    def _rephase(self) -> None:
        """Tell the owner the frames were re-anchored."""
        if self.on_rephase is not None:
            self.on_rephase()

    def _restart_window(self) -> None:
        """Start a new monitoring window (not one the plant ran for in whole)."""
        self.stats.restart_window()
        self._window_running = False

    def _prune(self) -> None:
        """Forget the input samples no frame needs any more."""
        if not self.mode.failed:
            self.inputs.prune(self.scheduler.stamp(self.simulation.n))

    def _advance(self) -> None:
        """Compute the next frame from the samples in force at its sample times."""
        sim = self.simulation
        t0 = self.scheduler.stamp(sim.n)
        start = time.perf_counter()
        try:
            finite, refused = advance_guarded(sim, self.inputs, t0, self.period, self._good_u,
                                              self.actuators)
        except (ArithmeticError, ValueError) as err:
            self._fail(f'the model failed at t = {sim.t:.6g} s: {err}')
            return
        self.stats.record_frame(time.perf_counter() - start)
        self._warn_refused(refused)
        if not finite:
            self._fail(f'the state is not finite at t = {sim.t:.6g} s (frame {sim.n}): '
                       + _format(self.state_names, sim.x))
            return
        self._good_u = self.inputs.sample(t0)

    def _warn_refused(self, refused: Iterable[tuple[str, float]]) -> None:
        """Warn about samples refused because they made a frame's result not finite."""
        for name, value in refused:
            self._log('warn', f"input '{name}' sample {value!r} makes the frame's result not "
                              f'finite; ignored, the previous sample stays '
                              f'({self.inputs.rejected[name]} rejected so far)', 'input refused')

    def _run_frame(self, n: int) -> list[Frame]:
        """Return frame ``n`` as published (computing it first), or nothing."""
        sim = self.simulation
        while not self.mode.failed and sim.n < n:
            self._advance()
        if self.mode.failed or n % self.values['publish_every']:
            return []
        stamp = self.scheduler.stamp(n)
        try:
            _, y, dx, refused = outputs_guarded(sim, self.inputs, stamp, self._good_u,
                                                self.actuators)
        except (ArithmeticError, ValueError) as err:
            self._fail(f'the model failed at t = {sim.t:.6g} s: {err}')
            return []
        self._warn_refused(refused)
        if not all_finite(y, dx):
            self._fail(f'the outputs or derivative are not finite at t = {sim.t:.6g} s '
                       f'(frame {n}): ' + _format(self.output_names, y) + '; '
                       + _format(self.state_names, dx))
            return []
        position = np.ravel(sim.x).tolist()       # plain floats, as the messages want
        values = dict(zip(self.state_names, position))
        values.update(zip(self.output_names, np.ravel(y).tolist()))
        return [Frame(n, stamp, self.state_names, position, np.ravel(dx).tolist(),
                      {name: values[name] for name in self.value_topics})]

    def _finish(self) -> None:
        """Stop at the model's stop time: no more frames until reset (mode ``finished``)."""
        self.mode.finish()
        self._log('info', f'reached the stop time of the model, t = '
                          f'{self.simulation.model.stop_time:g} s: the plant stops advancing '
                          '(mode finished; reset starts it again)')

    def _fail(self, reason: str) -> None:
        """Enter the fault state (logged once)."""
        if self.mode.fail(reason):
            self._log('error', f'fault: {reason}; publishing stopped until reset')

    # ---------------------------------------------------------------- services

    def reset(self) -> str:
        """
        Go back to the initial state; return what happened (a message).

        The histories are cleared, the fault too; the actuator faults stay
        in force but forget their history; the next wake-up (or step)
        re-anchors the frames at its time.
        """
        self.simulation.reset()
        self.actuators.reset()
        self.mode.reset()
        self.scheduler.restart(0)
        self._restart_window()
        message = f'{self.plant} reset to its initial state'
        self._log('info', message)
        return message

    def set_paused(self, paused: bool, now: int) -> str:
        """
        Pause (freeze the simulated time) or resume without catch-up at ``now`` [ns].

        Returns
        -------
        str
            What happened: ``paused``, ``already paused``, ``resumed`` or
            ``already running``.

        """
        was = self.mode.set_paused(paused)
        if paused:
            message = 'already paused' if was else 'paused'
            self.scheduler.pause()
        else:
            message = 'resumed' if was else 'already running'
            if was:
                self.scheduler.resume(now)
                if self.scheduler.started:
                    self._rephase()
        self._restart_window()
        self._log('info', f'{message} at simulated t = {self.simulation.t:.6g} s')
        return message

    # ------------------------------------------------------------- diagnostics

    def _last_frame(self) -> int:
        """Return the index of the last frame published (run), 0 before the first."""
        last = max(self.scheduler.next_frame - 1, 0)
        end = self.simulation.end_frame
        return last if end is None else min(last, end)

    def _stale_inputs(self, now: int) -> list[str]:
        """Return one description per stale input at ``now``; log the changes."""
        inputs, failsafe = self.inputs, self.inputs.failsafe
        stale_names = {name for name in self.input_names if inputs.stale(name, now)}
        stale = []
        for i, name in enumerate(self.input_names):
            if name in stale_names:
                age = inputs.age(name, now)
                stale.append(f"input '{name}' stale: " + (
                    'no sample yet' if age is None else f'last sample {age:.3g} s ago')
                    + f" (input_timeout {self.values['input_timeout']:g} s), using its "
                    f'failsafe value {failsafe[i]:g}')
        for name in sorted(stale_names - self._stale):
            self._log('warn', f"input '{name}' is stale; using its failsafe value")
        for name in sorted(self._stale - stale_names):
            self._log('info', f"input '{name}' is fresh again")
        self._stale = stale_names
        return stale

    def health(self, now: int) -> tuple[int, str, list[tuple[str, object]]]:
        """
        Return ``(level, message, values)``: the diagnostics at ``now`` [ns].

        Closes the monitoring window (as a diagnostics message does).
        """
        mode = self.mode.state
        window = self.stats.close_window(now * 1e-9,
                                         self.scheduler.progress(now) * self.step_size)
        window_running, self._window_running = self._window_running, mode == RUNNING
        stale = self._stale_inputs(now)
        with np.errstate(all='ignore'):
            notes = [] if self.mode.fault else list(
                self.simulation.model.health(self.simulation.x))
        injected = [f"actuator fault on input '{f.name}': {f.describe()}"
                    for f in self.actuators.active()]
        level, message = assess(mode, self.mode.fault, stale, window, window_running, notes,
                                injected)
        return level, message, self._health_values(now, mode, window, notes)

    def _health_values(self, now: int, mode: str, window: Window,
                       notes: Sequence[str]) -> list[tuple[str, object]]:
        """Return the diagnostics' ``(key, value)`` pairs."""
        stats, inputs, r, k = self.stats, self.inputs, self._report, PlantKeys
        lateness = stats.lateness() or (None, None, None)
        compute = stats.compute() or (None, None)
        values = [
            (k.PLANT, self.plant), (k.MODE, mode),
            (k.SIMULATED_TIME, self._last_frame() * self.step_size),
            (k.INTEGRATOR, self.values['integrator']),
            (k.INPUT_POLICY, self.values['input_policy']),
            (k.STEP_SIZE, self.step_size), (k.MAX_STABLE_STEP, float(r.max_step)),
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
        for name in self.input_names:
            values += [(input_key(k.INPUT_AGE, name), inputs.age(name, now)),
                       (input_key(k.INPUT_STALE, name), inputs.stale(name, now)),
                       (input_key(k.INPUT_REJECTED, name), inputs.rejected[name]),
                       (input_key(k.INPUT_ACCEPTED, name), inputs.accepted[name])]
        values += [(input_key(k.ACTUATOR_FAULT, f.name), f.describe())
                   for f in self.actuators.faults]
        values += [(k.MODEL_HEALTH, '; '.join(notes) or 'ok'),
                   (k.FAULT, self.mode.fault or '')]
        return values
