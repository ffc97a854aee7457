"""
The real-time health and latencies of an online run, from its records (numpy only).

The records are the monitor's (:class:`dynsim_ros.loop.online.monitor.Monitor`):
status records ``(arrival, level, message, values)`` and the run's
:class:`dynsim_ros.loop.judging.traces.Trace`.  Definitions of every number and of
the verdict: ``doc/loop.md``.
"""

from dataclasses import dataclass, field

from dynsim_ros.runtime.diagnostics import (
    CONTROLLER, ControllerKeys, ERROR, flag, input_key, number, PlantKeys, SENSOR, SensorKeys)
from dynsim_ros.runtime.event_interval import PREFIX
from dynsim_ros.runtime.plant_health import RUNNING
import numpy as np

#: Latency allowed beyond the sample times before a hop exceeds the offline model [s].
LATENCY_SLACK = 0.003

#: The plant's counters split at the step.
COUNTERS = (PlantKeys.SLIPS, PlantKeys.SLIPPED_FRAMES, PlantKeys.LATE_CALLBACKS,
            PlantKeys.CATCH_UP_FRAMES)


@dataclass
class Health:
    """
    The real-time health of an online run.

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
        ``command_plant``, ``loop`` (see :func:`latencies`).
    beyond_model, latency_samples : int
        How many of the ``plant_sensor`` and ``loop`` samples exceed the
        offline ``sample`` transport model (one plant frame, and one
        controller period plus one frame, each plus ``LATENCY_SLACK``), of
        how many.
    exit_codes : dict
        Exit status of each node after SIGINT (None if it had to be killed).
    problems : list of str
        Everything that makes the run unhealthy.
    clock : str
        ``wall``, ``paced`` or ``lockstep``.
    wall_time, sim_time : float or None
        Wall seconds the run took from its start (the clock's first tick) to
        the end of the judged window, and the simulated seconds in them.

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
    clock: str = 'wall'
    wall_time: float = None
    sim_time: float = None

    @property
    def real_time_factor(self):
        """Return simulated seconds per wall second of the run, or None."""
        if not self.wall_time or self.sim_time is None:
            return None
        return self.sim_time / self.wall_time

    @property
    def healthy(self):
        """Return whether nothing went wrong."""
        return not self.problems


def input_fed(statuses, input_name, before=None):
    """
    Return whether a plant status (arrived by ``before``) shows ``input_name`` received.

    An input has been received once its ``input_age.<input>`` is a number.
    """
    for arrival, _, _, values in list(statuses):
        if before is not None and arrival > before:
            break
        if number(values, input_key(PlantKeys.INPUT_AGE, input_name)) is not None:
            return True
    return False


def _after(sorted_times, times, strict=False):
    """Return, for each of ``times``, the first of ``sorted_times`` at (after) it, or NaN."""
    idx = np.searchsorted(sorted_times, times, side='right' if strict else 'left')
    out = np.full(len(times), np.nan)
    ok = idx < len(sorted_times)
    out[ok] = sorted_times[idx[ok]]
    return out


def latencies(stamps, measurements, commands, start, end):
    """
    Return the loop's latency samples, as lists of seconds.

    ``plant_sensor``: each measurement's arrival minus the latest frame stamp
    at or before it; ``sensor_command``: from each measurement to the next
    command's arrival; ``command_plant``: from each command to the first
    frame stamp at or after it; ``loop``: the last two chained.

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


def _plant_health(health, statuses, t_step, end, diagnostics_period):
    """Fill in the plant's share of ``health`` from its status records."""
    if not statuses:
        health.problems.append('no diagnostics from the plant')
        return
    k = PlantKeys
    _, level, message, values = statuses[-1]
    health.plant = dict(values)
    if level >= ERROR or values.get(k.FAULT):
        health.problems.append(f'plant fault: {values.get(k.FAULT) or message}')
    if values.get(k.MODE) != RUNNING:
        health.problems.append(f"plant mode '{values.get(k.MODE)}' at the end (not running)")
    before = [v for a, _, _, v in statuses if a <= t_step]
    for key in COUNTERS:
        total = number(values, key) or 0.0
        base = (number(before[-1], key) or 0.0) if before else 0.0
        health.window[key] = int(total - base)
        health.before_step[key] = int(base)
    if health.window[k.SLIPS]:
        health.problems.append(
            f'the plant slipped {health.window[k.SLIPS]} time(s) after the step '
            f'({health.window[k.SLIPPED_FRAMES]} frames): it fell behind real time by '
            'more than max_catch_up_frames')
    rtfs = [number(v, k.REAL_TIME_FACTOR) for a, _, _, v in statuses
            if t_step <= a <= end + 1.5 * diagnostics_period]
    rtfs = [r for r in rtfs if r is not None]
    health.rtf_min = min(rtfs) if rtfs else None


def stale_measurement(controller_statuses, start, end):
    """Return the first controller status message in [start, end] that reports stale, or None."""
    for arrival, _, message, values in controller_statuses:
        if start <= arrival <= end and flag(values, ControllerKeys.STALE):
            return message
    return None


def interval_mismatch(statuses, key):
    """
    Return the last status message that reports ``key`` (an interval mismatch), or None.

    An event-triggered sensor or controller sets ``interval_mismatch`` while
    its inputs do not come every ``sample_time``
    (:mod:`dynsim_ros.runtime.event_interval`); its message names both
    values.  The message is returned from that part on.
    """
    for _, _, message, values in reversed(list(statuses)):
        if flag(values, key):
            return message[max(message.find(PREFIX), 0):]
    return None


def assess(records, trace, t_step, duration, publish_period, controller_period,
           diagnostics_period):
    """
    Return the :class:`Health` of a finished run (without exit codes).

    Parameters
    ----------
    records : dict
        The monitor's status records: ``diagnostics`` (the plant's) and ``controller``.
    trace : dynsim_ros.loop.judging.traces.Trace
        The run's trace; ``extra`` has the frame ``stamps`` and their ``stamp_arrivals``.
    t_step, duration : float
        The step's arrival [s] and the judged window's length [s].
    publish_period : float
        Time between two published plant frames [s].
    controller_period : float
        The controller's sample time [s].
    diagnostics_period : float
        The plant's diagnostics period [s]: real-time factors reported up to
        1.5 periods after the window still count.

    """
    health = Health()
    end = t_step + duration
    _plant_health(health, records['diagnostics'], t_step, end, diagnostics_period)
    for role, keys in ((SENSOR, SensorKeys), (CONTROLLER, ControllerKeys)):
        # Their records are keyed by role (loop.monitor.STATUS_RECORDS).
        mismatch = interval_mismatch(records.get(role, ()), keys.INTERVAL_MISMATCH)
        if mismatch is not None:
            health.problems.append(f'the {role}: {mismatch}')
    stale = stale_measurement(records['controller'], t_step, end)
    if stale is not None:
        health.problems.append(f'the controller had a stale measurement during the run '
                               f'({stale})')
    stamps = np.asarray(trace.extra['stamps'], dtype=float)
    arrivals = np.asarray(trace.extra['stamp_arrivals'], dtype=float)
    k = (stamps >= t_step) & (stamps <= end)
    window = np.unique(stamps[k])
    health.frames_received = int(window.size)
    if window.size >= 2:
        expected = int(round((window[-1] - window[0]) / publish_period)) + 1
        health.frames_missing = max(0, expected - int(window.size))
        span = arrivals[k].max() - arrivals[k].min()
        health.rtf_stamps = float((window[-1] - window[0]) / span) if span > 0 else None
    health.latency = latencies(stamps, trace.measurement.t, trace.command.t, t_step, end)
    bounds = {'plant_sensor': publish_period + LATENCY_SLACK,
              'loop': controller_period + publish_period + LATENCY_SLACK}
    health.beyond_model = sum(int(np.sum(np.asarray(health.latency[key]) > bound))
                              for key, bound in bounds.items())
    health.latency_samples = sum(len(health.latency[key]) for key in bounds)
    return health
