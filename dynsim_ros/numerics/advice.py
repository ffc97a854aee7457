"""
Step-size advice: accuracy, cost and real-time fit of every integrator on one plant.

:func:`advise` judges each host-side method of the registry (every one but
``fmu_cosimulation``, whose model steps itself) on the plant's
eigenvalues (of its linearisation about the operating point for a
nonlinear plant) with :mod:`dynsim_ros.numerics.integrators.root_error`
and :mod:`dynsim_ros.numerics.integrators.stability`, and recommends the
cheapest method and step that meet the target error and run in real time
with the input policy.

Cost is derivative evaluations per simulated second; ``zoh``, which
evaluates no derivative, counts its update ``Phi x + Gamma u`` as one.  The
recommended step of a method is the largest 1-2-5 value (``..., 0.01, 0.02,
0.05, 0.1, ...`` s) not above its target step and, with an input
bandwidth, not above the step that keeps the input error ``|G - 1|``
within the target too.
"""

from dataclasses import dataclass
import math
import time

from dynsim_ros.numerics.integrators import HOST_INTEGRATORS, IntegratorError, INTEGRATORS
from dynsim_ros.numerics.integrators.root_error import (
    input_error, input_limited_step, mode_errors, split_zero, target_step, worst_error)
from dynsim_ros.numerics.integrators.stability import max_stable_step
from dynsim_ros.numerics.policies import (
    DEFAULT_POLICY, make_policy, PolicyError, STREAM_POLICIES)
from dynsim_ros.params.spec import Param
import numpy as np

#: The target of ``|e|`` (and of the input error ``|G - 1|``); default 0.1 %.
TARGET_ERROR = Param('target_error', 1e-3, 'largest characteristic-root error allowed',
                     minimum=0.0, min_exclusive=True, maximum=1.0)
#: The input bandwidth; 0 means no input error is judged.
INPUT_BANDWIDTH = Param('input_bandwidth', 0.0, 'highest frequency of the inputs '
                        '(0 = do not judge the input error)', unit='Hz', minimum=0.0)
#: Wall-clock time spent measuring the model's derivative [s].
TIMING_BUDGET = 0.02


@dataclass(frozen=True)
class MethodAdvice:
    """
    One integrator judged on one plant; numbers in SI, None where not applicable.

    Attributes
    ----------
    integrator : str
        The method's name.
    evaluations : int
        Its derivative evaluations per frame.
    applicable : str
        ``''``, or why the method cannot integrate the plant at all.
    realtime_compatible : bool
        Whether a plant node can run it with the input policy.
    max_stable_step : float or None
        Largest stable step [s] (``math.inf`` when unlimited).
    error_at_step : float or None
        Worst ``|e|`` at the step over the nonzero eigenvalues.
    worst_eigenvalue : complex or None
        The eigenvalue with that error [1/s].
    modes : tuple of ModeError
        Every nonzero mode at the step.
    target_step : float or None
        Largest step [s] with ``|e| <= target`` (``math.inf`` when unlimited).
    evaluations_per_second : float or None
        Derivative evaluations per simulated second at ``target_step`` [1/s].
    input_error : complex or None
        Gain and phase of the input path at the bandwidth and the step.
    input_step : float or None
        Largest step [s] with ``|G - 1| <= target`` at the bandwidth.
    recommended_step : float or None
        The 1-2-5 step meeting both (None when not real-time compatible).

    """

    integrator: str
    evaluations: int
    applicable: str
    realtime_compatible: bool
    max_stable_step: float = None
    error_at_step: float = None
    worst_eigenvalue: complex = None
    modes: tuple = ()
    target_step: float = None
    evaluations_per_second: float = None
    input_error: complex = None
    input_step: float = None
    recommended_step: float = None

    def run_step(self, step_size):
        """Return the step it would run at: the recommended one, ``step_size`` if unlimited."""
        if self.recommended_step is None or math.isfinite(self.recommended_step):
            return self.recommended_step
        return step_size

    def cost(self, step_size):
        """Return evaluations (zoh: updates) per simulated second at :meth:`run_step`."""
        step = self.run_step(step_size)
        return math.inf if step is None else max(self.evaluations, 1) / step


@dataclass(frozen=True)
class Advice:
    """
    The result of :func:`advise`.

    Attributes
    ----------
    step_size, target, bandwidth : float
        The step [s], the target ``|e|`` and the input bandwidth [Hz] (or None).
    policy : str
        The input policy.
    eigenvalues, zero : tuple of complex
        The nonzero eigenvalues and those at zero (skipped) [1/s].
    methods : tuple of MethodAdvice
        One per integrator, in registry order.
    best : MethodAdvice or None
        The recommendation; None when no method qualifies.
    best_mode : ModeError or None
        The recommendation's worst mode at the step it runs at.
    best_input : complex or None
        Its input error at the bandwidth at that step (None without a bandwidth).
    derivative_time : float
        Measured time of one derivative evaluation here [s].
    update_time : float or None
        Measured time of one ``zoh`` update [s] (None for a nonlinear plant).

    """

    step_size: float
    target: float
    bandwidth: float
    policy: str
    eigenvalues: tuple
    zero: tuple
    methods: tuple
    best: object
    best_mode: object
    best_input: complex
    derivative_time: float
    update_time: float

    def budget_share(self, method):
        """Return the share of a frame (at ``method.run_step``) its computation takes here."""
        step = method.run_step(self.step_size)
        if method.integrator == 'zoh':
            return self.update_time / step
        return method.evaluations * self.derivative_time / step


def nice_step(step):
    """Return the largest value of the 1-2-5 series not above ``step`` (``inf`` stays)."""
    if not math.isfinite(step) or step <= 0.0:
        return step
    decade = 10.0 ** math.floor(math.log10(step))
    for m in (5.0, 2.0, 1.0):
        if m * decade <= step * (1.0 + 1e-12):
            return m * decade
    return 0.5 * decade


def realtime_compatible(integrator, policy):
    """Return whether a plant node can run ``integrator`` with the policy ``policy``."""
    if policy not in STREAM_POLICIES:
        return False
    try:
        make_policy(policy).check(integrator)
    except PolicyError:
        return False
    return True


def time_call(function, budget=TIMING_BUDGET):
    """Return the median time [s] of one call of ``function()`` over about ``budget`` s."""
    function()
    batch, samples, start = 1, [], time.perf_counter()
    while True:
        t0 = time.perf_counter()
        for _ in range(batch):
            function()
        elapsed = time.perf_counter() - t0
        if elapsed < 1e-4:
            batch *= 4
            continue
        samples.append(elapsed / batch)
        if time.perf_counter() - start > budget and len(samples) >= 5:
            return float(np.median(samples))


def _judge(integrator, model, eigenvalues, step_size, target, policy, bandwidth, step_range):
    """Return the :class:`MethodAdvice` of one integrator."""
    try:
        integrator.check(model)
    except IntegratorError as err:
        return MethodAdvice(integrator.name, integrator.evaluations, str(err),
                            realtime_compatible(integrator, policy))
    compatible = realtime_compatible(integrator, policy)
    modes = tuple(mode_errors(integrator, eigenvalues, step_size))
    worst = max(modes, key=lambda m: m.magnitude, default=None)
    limit = target_step(integrator, eigenvalues, target) if modes else math.inf
    evaluations = None
    if math.isfinite(limit):
        evaluations = integrator.evaluations / limit
    gain = step = None
    if bandwidth is not None:
        gain = input_error(integrator, policy, 2.0 * math.pi * bandwidth * step_size)
        step = input_limited_step(integrator, policy, bandwidth, target)
    recommended = None
    if compatible:
        recommended = nice_step(min(limit, math.inf if step is None else step))
        if math.isfinite(recommended):  # unlimited: run_step gives the step judged
            recommended = min(recommended, nice_step(step_range[1]))
            if recommended < step_range[0]:
                recommended = None
    return MethodAdvice(
        integrator.name, integrator.evaluations, '', compatible,
        max_stable_step(integrator, eigenvalues),
        None if worst is None else worst.magnitude,
        None if worst is None else worst.eigenvalue, modes, limit if modes else None,
        evaluations, gain, step, recommended)


def advise(model, eigenvalues, step_size, target=TARGET_ERROR.default, policy=DEFAULT_POLICY,
           bandwidth=None, x=None, u=None, step_range=(0.0, math.inf)):
    """
    Judge every integrator on ``model`` and recommend one.

    Parameters
    ----------
    model : dynsim_ros.models.base.Model
        The plant (checks ``zoh`` and gives the derivative to time).
    eigenvalues : array_like of complex
        The plant's eigenvalues at the operating point [1/s].
    step_size : float
        The step to judge [s].
    target : float
        Target ``|e|``.
    policy : str
        Input policy name.
    bandwidth : float, optional
        Input bandwidth [Hz] for the input error (None or 0: not judged).
    x, u : array_like, optional
        Operating point at which the derivative is timed (default: the
        initial state and zero inputs).
    step_range : tuple of float
        The steps a plant node can run ``(low, high)`` [s]: a recommended
        step is at most ``high``; a method whose step would be below ``low``
        is not recommended.

    Returns
    -------
    Advice
        Every method's numbers and the recommendation.

    """
    bandwidth = bandwidth or None
    nonzero, zero = split_zero(eigenvalues)
    methods = tuple(_judge(cls(), model, nonzero, step_size, target, policy, bandwidth,
                           step_range) for cls in HOST_INTEGRATORS.values())
    candidates = [m for m in methods
                  if not m.applicable and m.realtime_compatible and m.recommended_step]
    best = min(candidates, key=lambda m: m.cost(step_size), default=None)
    best_mode = best_input = None
    if best is not None:
        run_step = best.run_step(step_size)
        best_mode = worst_error(INTEGRATORS[best.integrator](), nonzero, run_step)
        if bandwidth is not None:
            best_input = input_error(INTEGRATORS[best.integrator](), policy,
                                     2.0 * math.pi * bandwidth * run_step)
    x = np.asarray(model.initial_state() if x is None else x, dtype=float)
    u = np.zeros(len(model.input_names)) if u is None else np.asarray(u, dtype=float)
    derivative_time = time_call(lambda: model.f(0.0, x, u))
    update_time = None
    if model.linear:
        zoh = INTEGRATORS['zoh']()
        zoh.matrices(model, step_size)
        update_time = time_call(lambda: zoh.step(model, 0.0, x, step_size, lambda c: u))
    return Advice(float(step_size), float(target), bandwidth, policy, nonzero, zero, methods,
                  best, best_mode, best_input, derivative_time, update_time)
