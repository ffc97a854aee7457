"""
Keep one frame's bad input from taking a plant down, without ROS.

Every input sample a plant takes is finite and within the input's physical
range, and its step size is stable; yet a frame's result can still be not
finite: a model parameter that is huge, but finite, times an allowed input
overflows (an ``lti`` with ``b = 1e303`` and an input of 10).  That is the
input's doing, not the model's.  So when a frame's state (or its outputs
and derivative) is not finite, the frame is computed again with the inputs
of the last good frame in place of the samples that differ from them; those
samples are refused and counted like any other bad sample.  Only when the
result is still not finite (the model diverges on its own, or its
parameters overflow with any input) does the plant enter its fault state.
"""

import math

import numpy as np


def all_finite(*arrays) -> bool:
    """Return whether every value of every array is finite (per frame: plain floats, fast)."""
    for a in arrays:
        for value in (a.ravel() if isinstance(a, np.ndarray) else np.ravel(a)).tolist():
            if not math.isfinite(value):
                return False
    return True


def _refuse_differing(inputs, until, used, good):
    """Refuse the samples in force by ``until`` that differ from ``good``; return them."""
    refused = []
    for i, name in enumerate(inputs.names):
        if used[i] != good[i]:
            inputs.refuse(name, until, good[i])
            refused.append((name, float(used[i])))
    return refused


def _as_is(u, t):
    """Return the input vector unchanged (no actuator faults)."""
    return u


def advance_guarded(sim, inputs, t0, h_ns, good, actuators=_as_is):
    """
    Advance ``sim`` one frame from the samples of ``inputs``, guarding its result.

    Parameters
    ----------
    sim : dynsim_ros.numerics.simulation.Simulation
        The plant's simulation.
    inputs : dynsim_ros.runtime.input_stream.InputStream
        Its input samples.
    t0 : int
        Clock time of the frame's start [ns].
    h_ns : int
        Frame length [ns].
    good : numpy.ndarray
        The input vector of the last frame whose result was finite.
    actuators : callable, optional
        ``actuators(u, t)`` returns what the model gets for the received
        samples ``u`` at clock time ``t`` [ns] (the actuator faults).

    Returns
    -------
    (bool, list of (str, float))
        Whether the new state is finite, and the samples refused on the way
        (input name, value).  Model errors (ArithmeticError, ValueError)
        propagate.

    """
    times = sim.sample_times()          # before the step: a method's may change with it
    snapshot = sim.snapshot()

    def sampled(c):
        """Return what the model gets at frame part ``c``."""
        t = t0 + round(c * h_ns)
        return actuators(inputs.sample(t), t)
    with np.errstate(all='ignore'):
        sim.advance(sampled)
        if all_finite(sim.x):
            return True, []
        times = [t0 + round(c * h_ns) for c in times]
        refused = []
        for t in times:
            refused += _refuse_differing(inputs, max(times), inputs.sample(t), good)
        if not refused:
            return False, []
        sim.restore(snapshot)
        sim.advance(sampled)
        return all_finite(sim.x), refused


def outputs_guarded(sim, inputs, t, good, actuators=_as_is):
    """
    Return ``(u, y, dx, refused)`` at the current frame for the samples in force at ``t``.

    ``u`` is what the model gets (after ``actuators``, as in
    :func:`advance_guarded`), ``y`` and ``dx`` are the outputs and the
    derivative; when they are not
    finite, the samples that differ from ``good`` are refused (see
    :func:`advance_guarded`) and both are computed again.  The caller checks
    that the final ``y`` and ``dx`` are finite.
    """
    with np.errstate(all='ignore'):
        raw = inputs.sample(t)
        u = actuators(raw, t)
        y, dx = sim.outputs(u), sim.derivative(u)
        if all_finite(y, dx):
            return u, y, dx, []
        refused = _refuse_differing(inputs, t, raw, good)
        if refused:
            u = actuators(inputs.sample(t), t)
            y, dx = sim.outputs(u), sim.derivative(u)
        return u, y, dx, refused
