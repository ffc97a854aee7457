"""
The health verdict of a running plant, without ROS.

:func:`assess` turns what a plant node knows into a level and a one-line
message, with these thresholds (the levels of
:mod:`dynsim_ros.runtime.diagnostics`):

- ``ERROR``: the plant is in its fault state (its state, outputs or
  derivative stopped being finite, or the model failed); it stays there
  until reset.
- ``WARN``: an input is stale (older than ``input_timeout``, or none
  received within ``input_timeout`` of the start) and takes its failsafe
  value; or the plant slipped (fell more than ``max_catch_up_frames``
  behind and dropped frames) in the last monitoring window; or the clock
  went backwards in it; or, while running for the whole window, the
  real-time factor was off 1 by more than ``RTF_TOLERANCE``; or an
  injected actuator fault is in force (:mod:`dynsim_ros.faults.actuator`).
- ``OK`` when finished (the model's stop time is reached; nothing runs).
- ``OK`` otherwise: running, paused or waiting for the clock; physical
  notes of the model (a tank empty or at its rim) are added to the
  message but do not raise the level.
"""

from dynsim_ros.runtime.diagnostics import ERROR, OK, WARN

#: Largest accepted deviation of the real-time factor from 1 (5 %).
RTF_TOLERANCE = 0.05

#: The plant's modes as reported.
RUNNING, PAUSED, WAITING, FAULT = 'running', 'paused', 'waiting for clock', 'fault'
#: The mode of a plant that reached its model's stop time (an FMU's stopTime).
FINISHED = 'finished'


def assess(mode, fault=None, stale=(), window=None, window_running=False, notes=(),
           injected=()):
    """
    Return ``(level, message)`` for a plant.

    Parameters
    ----------
    mode : str
        ``RUNNING``, ``PAUSED``, ``WAITING``, ``FINISHED`` or ``FAULT``.
    fault : str, optional
        Why the plant is in its fault state.
    stale : sequence of str
        One description per stale input.
    window : dynsim_ros.runtime.timing_stats.Window, optional
        The last monitoring window.
    window_running : bool
        Whether the plant ran for the whole window (the real-time factor is
        judged only then).
    notes : sequence of str
        The model's physical notes (``Model.health``).
    injected : sequence of str
        One description per injected fault in force.

    """
    if fault is not None or mode == FAULT:
        return ERROR, f'fault: {fault or "unknown"}; call reset'
    if mode == FINISHED:
        return OK, 'finished: reached the stop time of the model; call reset to run again'
    reasons = list(injected) + list(stale)
    if window is not None:
        if window.slips:
            reasons.append(f'slipped {window.slips} time(s) in the last window '
                           '(fell behind by more than max_catch_up_frames)')
        if window.backward_jumps:
            reasons.append(f'clock went backwards {window.backward_jumps} time(s) '
                           'in the last window')
        rtf = window.real_time_factor
        if (window_running and mode == RUNNING and rtf is not None
                and abs(rtf - 1.0) > RTF_TOLERANCE):
            reasons.append(f'real-time factor {rtf:.3f} is off 1 by more than '
                           f'{RTF_TOLERANCE:.0%}')
    if reasons:
        return WARN, '; '.join(reasons)
    return OK, '; '.join([mode, *notes])
