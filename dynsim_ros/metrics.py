"""
Step-response metrics of a sampled signal, as pure functions.

:func:`step_info` follows the usual control-engineering definitions (the
ones of python-control's ``step_info``), stated here because the details
differ between tools:

- the step happens at ``t[0]``; every time is measured from ``t[0]``;
- ``y0`` is the value before the step (default ``y[0]``) and ``yfinal`` the
  value the response should reach, i.e. the setpoint (default ``y[-1]``);
  percentages are of the step size ``|yfinal - y0|``;
- crossing times are interpolated linearly between samples.

:func:`peak_abs` gives the largest excursion of a signal that should stay
at zero, e.g. a displacement driven by a disturbance.
"""

import math

import numpy as np


def _arrays(t, y):
    """Return ``t`` and ``y`` as equal-length float arrays, checked."""
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.size != y.size:
        raise ValueError(f't and y differ in length ({t.size} and {y.size})')
    if t.size < 2:
        raise ValueError(f'a step response needs at least 2 samples (got {t.size})')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ValueError('t and y must be finite numbers')
    if np.any(np.diff(t) < 0.0):
        raise ValueError('t must not decrease')
    return t, y


def _first_crossing(t, z, level):
    """
    Return the first time ``z`` reaches ``level`` (``z`` starts below it), or NaN.

    The crossing is interpolated between the two samples that bracket it.
    """
    above = np.nonzero(z >= level)[0]
    if above.size == 0:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    z0, z1 = z[i - 1], z[i]
    frac = (level - z0) / (z1 - z0) if z1 != z0 else 1.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def step_info(t, y, y0=None, yfinal=None, settling_threshold=0.02, rise_limits=(0.1, 0.9)):
    """
    Return the step-response characteristics of the samples ``(t, y)``.

    Parameters
    ----------
    t : array_like
        Sample times [s], not decreasing; the step is at ``t[0]``.
    y : array_like
        The response, one value per time.
    y0 : float, optional
        Value before the step (default ``y[0]``).
    yfinal : float, optional
        Value the response should settle at, e.g. the setpoint after the
        step (default ``y[-1]``, the response's own final value).
    settling_threshold : float
        Half-width of the settling band as a fraction of the step size.
    rise_limits : (float, float)
        Fractions of the step between which the rise time is measured.

    Returns
    -------
    dict
        ``rise_time`` [s]: from the first time ``y`` reaches
        ``y0 + rise_limits[0] (yfinal - y0)`` to the first time it reaches
        ``y0 + rise_limits[1] (yfinal - y0)`` (NaN if never).
        ``settling_time`` [s]: from ``t[0]`` to the last time ``y`` is outside
        ``yfinal +- settling_threshold |yfinal - y0|`` (0 if never outside,
        NaN if still outside at the last sample).
        ``overshoot`` [%]: how far ``y`` goes beyond ``yfinal`` in the
        direction of the step, in percent of the step (0 if never).
        ``undershoot`` [%]: how far ``y`` goes from ``y0`` against the step
        direction, in percent of the step (0 if never).
        ``peak``: the value of ``y`` farthest from ``y0`` in the direction of
        the step; ``peak_time`` [s] when it first occurs, from ``t[0]``.
        ``final_value``: ``y[-1]``.
        ``steady_state_error`` [%]: ``|yfinal - y[-1]|`` in percent of the step.

    Raises
    ------
    ValueError
        For inconsistent or non-finite samples, or a zero step
        (``yfinal == y0``).

    """
    t, y = _arrays(t, y)
    y0 = float(y[0]) if y0 is None else float(y0)
    yfinal = float(y[-1]) if yfinal is None else float(yfinal)
    low, high = (float(v) for v in rise_limits)
    if not 0.0 <= low < high <= 1.0:
        raise ValueError(f'rise_limits {rise_limits!r} must satisfy 0 <= low < high <= 1')
    if not settling_threshold > 0.0:
        raise ValueError(f'settling_threshold {settling_threshold!r} must be > 0')
    step = yfinal - y0
    if step == 0.0 or not math.isfinite(step):
        raise ValueError(f'no step: y0 = {y0:g} and yfinal = {yfinal:g}')
    # z is the response normalised to the step: 0 before it, 1 at the target.
    z = (y - y0) / step
    tr_low = _first_crossing(t, z, low)
    tr_high = _first_crossing(t, z, high)
    rise_time = tr_high - tr_low
    outside = np.nonzero(np.abs(z - 1.0) > settling_threshold)[0]
    if outside.size == 0:
        settling_time = 0.0
    elif outside[-1] == z.size - 1:
        settling_time = math.nan
    else:
        i = int(outside[-1])
        # Interpolate where |z - 1| comes back to the band edge between i and i + 1.
        edge = 1.0 + math.copysign(settling_threshold, z[i] - 1.0)
        d0, d1 = z[i] - edge, z[i + 1] - edge
        frac = d0 / (d0 - d1) if d0 != d1 else 1.0
        settling_time = float(t[i] + frac * (t[i + 1] - t[i]) - t[0])
    k = int(np.argmax(z))
    return {
        'rise_time': float(rise_time),
        'settling_time': float(settling_time),
        'overshoot': float(max(0.0, z[k] - 1.0) * 100.0),
        'undershoot': float(max(0.0, -float(np.min(z))) * 100.0),
        'peak': float(y[k]),
        'peak_time': float(t[k] - t[0]),
        'final_value': float(y[-1]),
        'steady_state_error': float(abs(1.0 - z[-1]) * 100.0),
    }


def crossing_time(t, y, y0, yfinal, fraction):
    """
    Return when ``y`` first reaches ``y0 + fraction (yfinal - y0)``, from ``t[0]`` [s].

    The crossing is interpolated as in :func:`step_info` (its rise time is
    the difference of two of these); NaN if it never does.
    """
    t, y = _arrays(t, y)
    step = float(yfinal) - float(y0)
    if step == 0.0 or not math.isfinite(step):
        raise ValueError(f'no step: y0 = {y0:g} and yfinal = {yfinal:g}')
    return _first_crossing(t, (y - float(y0)) / step, float(fraction)) - float(t[0])


def peak_abs(t, y):
    """
    Return ``(peak, peak_time)``: the largest ``|y|`` and when it first occurs.

    ``peak_time`` is measured from ``t[0]`` [s].

    Raises
    ------
    ValueError
        For inconsistent or non-finite samples.

    """
    t, y = _arrays(t, y)
    k = int(np.argmax(np.abs(y)))
    return float(abs(y[k])), float(t[k] - t[0])
