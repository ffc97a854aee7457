"""
Run a plant offline, as fast as possible, with the objects the plant node uses.

:func:`run` steps the simulation of a plant setup
(:func:`dynsim_ros.settings.plant_setup.setup_plant`, the recipe of the node)
from ``t = 0`` to the end and returns every frame.  Inputs are functions of time.  With
the ``exact`` policy the integrator stages get those functions at their own
times; with a stream policy (``hold``, ``subframe``, ...) the run does what a
node's input stream would: at each time the policy samples (``t_n + c h``)
it records the input function's value there, as a node records the latest
value received, and the policy builds the stage inputs from those samples.
"""

import math

from dynsim_ros.params.spec import ParameterError
import numpy as np

#: Longest run :func:`run` accepts, in frames.
MAX_FRAMES = 10_000_000
#: A quotient ``duration / step_size`` within this relative tolerance of a whole
#: number counts as that number (``0.3 / 0.1`` is ``2.9999999999999996``).
WHOLE_FRAME_RTOL = 1e-9


def frame_count(duration, step_size):
    """
    Return the number of frames of a run: the whole steps in ``duration``.

    The run ends at the last frame time ``n h`` that is not after the
    duration: ``floor(duration / step_size)`` frames, where a quotient within
    ``WHOLE_FRAME_RTOL`` of a whole number (a floating-point rounding of an
    exact multiple) counts as that number.  See :func:`whole_frames`.

    Raises
    ------
    ValueError
        When either is not a finite number > 0 (a ParameterError), the
        duration is shorter than one step, or the run is longer than
        ``MAX_FRAMES`` frames.

    """
    for name, value in (('step_size', step_size), ('duration', duration)):
        if (isinstance(value, bool) or not isinstance(value, (int, float, np.floating))
                or not math.isfinite(value) or value <= 0.0):
            raise ParameterError(name, value, 'a finite number > 0 [s]')
    frames, _ = whole_frames(duration, step_size)
    if frames < 1:
        raise ParameterError('duration', duration,
                             f'at least one step_size ({float(step_size):g} s)')
    if frames > MAX_FRAMES:
        raise ValueError(f'duration {duration!r} s / step_size {step_size!r} s = {frames} '
                         f'frames is more than the limit of {MAX_FRAMES}')
    return frames


def whole_frames(duration, step_size):
    """
    Return ``(frames, exact)``: the whole steps in ``duration`` and whether they fill it.

    ``exact`` is False when the duration is not a whole number of steps
    (beyond ``WHOLE_FRAME_RTOL``); the run then stops at ``frames * step_size``,
    before the duration.
    """
    ratio = float(duration) / float(step_size)
    nearest = round(ratio)
    if abs(ratio - nearest) <= WHOLE_FRAME_RTOL * max(1.0, nearest):
        return int(nearest), True
    return int(math.floor(ratio)), False


def input_function(model, inputs=None):
    """
    Return ``u(t)``: the model's input vector from per-input functions of time.

    Parameters
    ----------
    model : dynsim_ros.models.base.Model
        Gives ``input_names`` and ``input_range``.
    inputs : dict, optional
        Input name -> callable of time [s] returning a number; inputs not
        given are 0.

    Returns
    -------
    callable
        ``u(t)``; its attribute ``u.before(t)`` is the input just before
        ``t``, from each function's own ``before`` (see
        :meth:`dynsim_ros.numerics.signals.Signal.before`) where it has one.

    Raises
    ------
    ValueError
        For a name that is not one of the model's inputs (at once) and, when
        ``u(t)`` is called, for a value that is not finite or is outside the
        input's allowed range.

    """
    inputs = dict(inputs or {})
    names = tuple(model.input_names)
    unknown = [name for name in inputs if name not in names]
    if unknown:
        raise ValueError(f"unknown input '{unknown[0]}' for plant '{model.name}'; its inputs: "
                         + (', '.join(names) or 'none'))
    given = [(i, inputs[name], *model.input_range(name))
             for i, name in enumerate(names) if name in inputs]
    size = len(names)

    def refuse(i, value, t, low, high):
        """Raise unless ``value`` is a finite number in ``[low, high]``."""
        if (isinstance(value, bool) or not isinstance(value, (int, float, np.number))
                or not math.isfinite(value) or not low <= value <= high):
            raise ValueError(
                f"input '{names[i]}' = {value!r} at t = {t:g} s is not allowed: "
                f'a finite number in [{low:g}, {high:g}]')

    def sampler(entries):
        """Return ``f(t)``: the input vector of ``entries`` ``(i, function, low, high)``."""
        def at(t):
            """Return the input vector at ``t`` [s]."""
            values = np.zeros(size)
            for i, function, low, high in entries:
                value = function(t)
                # Fast path: a float in range that is not infinite (inf - inf is nan).
                if not (value.__class__ is float and low <= value <= high
                        and value - value == 0.0):
                    refuse(i, value, t, low, high)
                values[i] = value
            return values
        return at

    u = sampler(given)
    # Just before t: each function's own ``before`` where it has one.
    u.before = sampler([(i, getattr(f, 'before', f), low, high) for i, f, low, high in given])
    return u


def run(setup, duration):
    """
    Simulate a plant setup from ``t = 0`` to ``duration``; return every frame.

    Parameters
    ----------
    setup : dynsim_ros.settings.plant_setup.PlantSetup
        The checked plant (:func:`dynsim_ros.settings.plant_setup.setup_plant`,
        or :func:`~dynsim_ros.settings.plant_setup.open_loop_setup` for input
        functions): its simulation is stepped from its initial state, with
        its known input ``setup.inputs`` (``u(t)``), or without one its
        failsafe inputs throughout; with its substeps, one row per frame.
    duration : float
        End time [s]; the run has the whole frames in it (:func:`frame_count`),
        so it ends at the last ``t_n`` that is not after ``duration``, or
        earlier at the model's stop time (``model.stop_time``).

    Returns
    -------
    t : numpy.ndarray
        ``t_n = n h`` for ``n = 0 .. N``, shape ``(N + 1,)``.
    states : numpy.ndarray
        ``x_n``, shape ``(N + 1, len(model.state_names))``.
    outputs : numpy.ndarray
        ``g(t_n, x_n, u(t_n))``, shape ``(N + 1, len(model.output_names))``.

    Raises
    ------
    ValueError
        For a bad duration, or an input value out of its range at run time.

    """
    sim = setup.simulation
    h = sim.step_size
    frames = frame_count(duration, h)
    u = setup.inputs
    if u is None:
        u = lambda t, failsafe=setup.failsafe: failsafe  # noqa: E731
    if sim.n:
        sim.reset()
    if sim.end_frame is not None:
        frames = min(frames, sim.end_frame)
    model = sim.model
    times = np.empty(frames + 1)
    states = np.empty((frames + 1, len(model.state_names)))
    outputs = np.empty((frames + 1, len(model.output_names)))
    with np.errstate(all='ignore'):
        for n in range(frames + 1):
            t = sim.t
            times[n] = t
            states[n] = sim.x
            outputs[n] = sim.outputs(u(t))
            if n < frames:
                sim.advance(lambda c, t=t: u(t + c * h))
    return times, states, outputs
