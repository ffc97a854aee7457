"""
Step-size stability check: the plant's eigenvalues against the method's region.

A fixed-step method applied to ``x' = lambda x`` multiplies the state by the
roots ``zeta`` of its characteristic polynomial in ``z = lambda h``
(:meth:`dynsim_ros.numerics.integrators.base.Integrator.characteristic_polynomial`):
``zeta - R(z)`` for Runge-Kutta methods, ``rho(zeta) - z sigma(zeta)`` for
Adams-Bashforth, a quadratic for ``rtam2`` and ``zeta - exp(z)`` for ``zoh``.
A step is stable when every root has ``|zeta| <= 1`` for every eigenvalue
of the plant (of its linearisation about the initial state and zero input
for a nonlinear model).

Only eigenvalues with a negative real part limit the step.  One with
``Re >= 0`` (a pure integrator such as an aircraft's pitch angle, an
undamped or an unstable mode) gives a solution that does not decay, and no
step makes the simulation decay either, so it is skipped; so is one whose
real part is within ``NEUTRAL_RTOL`` of zero relative to the largest
eigenvalue magnitude (an eigenvalue that is zero but computed with rounding
errors, or a mode so lightly damped that its limit cannot be resolved in
double precision).

The largest stable step is the largest ``h`` such that every ``h'`` in
``(0, h]`` is stable: for each eigenvalue the ray ``z = r lambda / |lambda|``
is scanned on a logarithmic grid of ``r`` from ``Z_MIN`` to ``Z_MAX`` and the
first crossing out of the region is refined by bisection; ``h = r /
|lambda|``.  A ray still inside the region at ``Z_MAX`` counts as unlimited
(``math.inf``); that holds for ``zoh``, whose region is the whole left
half-plane.
"""

from dataclasses import dataclass
import math

from dynsim_ros.numerics.integrators import make_integrator
import numpy as np

#: Real parts within this fraction of the largest |eigenvalue| of zero count as zero.
NEUTRAL_RTOL = 1e-6
#: Smallest and largest ``|z| = |lambda| h`` scanned along each ray.
Z_MIN = 1e-9
Z_MAX = 1e3
#: Number of grid points of the scan (relative spacing about 0.7 %).
GRID_POINTS = 4000
#: Allowed excess of ``|zeta|`` over 1 (rounding of the computed roots).
ROOT_TOL = 1e-14


class StabilityError(ValueError):
    """A step size that is unstable for the chosen method on the chosen plant."""


@dataclass(frozen=True)
class StabilityReport:
    """
    Result of :func:`check_step`.

    Attributes
    ----------
    model, integrator : str
        Names of the plant and the method.
    step_size : float
        The step size checked [s].
    stable : bool
        Whether ``step_size <= max_step``.
    max_step : float
        Largest stable step [s]; ``math.inf`` when unlimited.
    margin : float
        ``max_step / step_size`` (above 1 when stable).
    eigenvalues : tuple of complex
        The eigenvalues that limit the step (negative real part) [1/s].
    skipped : tuple of complex
        The eigenvalues with ``Re >= 0``, which no step size can stabilise.
    limiting_eigenvalue : complex or None
        The eigenvalue that sets ``max_step``; None when unlimited.

    """

    model: str
    integrator: str
    step_size: float
    stable: bool
    max_step: float
    margin: float
    eigenvalues: tuple
    skipped: tuple
    limiting_eigenvalue: object

    @property
    def message(self):
        """Return the explanation of an unstable step (as raised), or '' when stable."""
        if self.stable:
            return ''
        step, limit = format_steps(self.step_size, self.max_step)
        return (f"step_size {step} s is unstable for '{self.integrator}' on "
                f"'{self.model}' (limiting eigenvalue "
                f'{format_eigenvalue(self.limiting_eigenvalue)} 1/s); the largest stable '
                f'step is {limit} s; choose a smaller step_size, another '
                'integrator, or allow_unstable')


def format_steps(step_size, max_step):
    """
    Return ``step_size`` and ``max_step`` as text, with enough digits to tell them apart.

    Four significant digits at least (``2401`` and ``2400``); more when those
    print alike, as a step just beyond the limit would (``2400 s`` is unstable
    for Euler on a ``tau = 1199.9998 s`` tank: its limit is ``2399.9995``).
    """
    for digits in range(4, 18):
        texts = (f'{step_size:.{max(digits, 6)}g}', f'{max_step:.{digits}g}')
        if step_size == max_step or float(texts[0]) != float(texts[1]):
            break
    return texts


def roots(integrator, z):
    """
    Return the roots ``zeta`` of ``integrator``'s characteristic polynomial.

    Shape ``(len(z), k)`` for ``k`` roots per ``z = lambda h``, in no
    particular order (the eigenvalues of the companion matrix).
    """
    poly = integrator.characteristic_polynomial(z)
    poly = poly[:, 1:] / poly[:, :1]
    if poly.shape[1] == 1:
        return -poly
    k = poly.shape[1]
    companion = np.zeros((len(poly), k, k), dtype=complex)
    companion[:, 0, :] = -poly
    companion[:, np.arange(1, k), np.arange(k - 1)] = 1.0
    return np.linalg.eigvals(companion)


def spectral_radius(integrator, z):
    """Return the largest ``|zeta|`` of ``integrator`` for each ``z = lambda h``."""
    return np.abs(roots(integrator, z)).max(axis=-1)


def ray_limit(integrator, direction):
    """
    Return the largest ``r`` with every ``z = r' direction``, ``0 < r' <= r``, stable.

    ``direction`` is a complex number of modulus 1 with a negative real part.
    Returns ``math.inf`` when the ray is stable up to ``Z_MAX``.
    """
    r = np.geomspace(Z_MIN, Z_MAX, GRID_POINTS)
    unstable = spectral_radius(integrator, r * direction) > 1.0 + ROOT_TOL
    if not unstable.any():
        return math.inf
    i = int(np.argmax(unstable))
    low, high = (r[i - 1] if i else 0.0), r[i]
    while True:
        middle = 0.5 * (low + high)
        if middle in (low, high):
            return float(low)
        if spectral_radius(integrator, [middle * direction])[0] > 1.0 + ROOT_TOL:
            high = middle
        else:
            low = middle


def split_eigenvalues(eigenvalues):
    """Return ``(limiting, skipped)``: the eigenvalues with ``Re < 0`` and the others."""
    eigenvalues = [complex(e) for e in np.atleast_1d(np.asarray(eigenvalues, dtype=complex))]
    scale = max((abs(e) for e in eigenvalues), default=0.0)
    limiting = tuple(e for e in eigenvalues if e.real < -NEUTRAL_RTOL * scale)
    skipped = tuple(e for e in eigenvalues if e.real >= -NEUTRAL_RTOL * scale)
    return limiting, skipped


def _tightest(integrator, limiting):
    """Return ``(max_step, eigenvalue)`` over the limiting eigenvalues, or ``(inf, None)``."""
    best = (math.inf, None)
    for e in limiting:
        if e.imag < 0.0 and e.conjugate() in limiting:
            continue  # its conjugate has the same limit
        h = ray_limit(integrator, e / abs(e)) / abs(e)
        if h < best[0]:
            best = (h, e)
    return best


def max_stable_step(integrator, eigenvalues):
    """
    Return the largest stable step [s] of ``integrator`` for these eigenvalues.

    Parameters
    ----------
    integrator : dynsim_ros.numerics.integrators.base.Integrator
        The method.
    eigenvalues : array_like of complex
        The plant's eigenvalues [1/s]; only those with ``Re < 0`` count.

    Returns
    -------
    float
        The largest ``h`` with every step in ``(0, h]`` stable; ``math.inf``
        when no eigenvalue limits it.

    """
    return _tightest(integrator, split_eigenvalues(eigenvalues)[0])[0]


def plant_eigenvalues(model, x=None, u=None):
    """
    Return the eigenvalues [1/s] of ``model`` (its linearisation if nonlinear).

    ``x`` and ``u`` are the operating point of a nonlinear model (default:
    the initial state and zero inputs).

    Raises
    ------
    StabilityError
        When the linearisation is not finite.

    """
    a = np.asarray(model.linearize(x, u)[0], dtype=float)
    if not np.all(np.isfinite(a)):
        raise StabilityError(
            f"cannot check the step size for model '{model.name}': its linearisation "
            'about the operating point is not finite')
    return np.linalg.eigvals(a) if a.size else np.zeros(0, dtype=complex)


def format_eigenvalue(e):
    """Return ``e`` as text: ``-12.3`` or ``-1.61 +/- 5.8j`` (a conjugate pair)."""
    e = complex(e)
    if e.imag == 0.0:
        return f'{e.real:.4g}'
    return f'{e.real:.4g} +/- {abs(e.imag):.4g}j'


def check_step(model, integrator, step_size, allow_unstable=False, x=None, u=None):
    """
    Check that ``step_size`` is stable for ``integrator`` on ``model``.

    Parameters
    ----------
    model : dynsim_ros.models.base.Model
        The plant; nonlinear plants are linearised about ``(x, u)``.
    integrator : Integrator or str
        The method, or its name.
    step_size : float
        Frame length [s].
    allow_unstable : bool
        Return the report of an unstable step instead of raising.
    x, u : array_like, optional
        Operating point of a nonlinear plant (default: initial state, zero input).

    Returns
    -------
    StabilityReport
        The verdict, the largest stable step and the margin; for an allowed
        unstable step its ``message`` is the text that would have been raised.

    Raises
    ------
    StabilityError
        For a step size that is not positive and finite, for a plant that
        cannot be linearised, or for an unstable step unless
        ``allow_unstable``; the message gives the largest stable step.

    """
    if isinstance(integrator, str):
        integrator = make_integrator(integrator)
    try:
        step_size = float(step_size)
    except (TypeError, ValueError):
        step_size = math.nan
    if not (math.isfinite(step_size) and step_size > 0.0):
        raise StabilityError(f'step_size {step_size!r} s is not allowed: it must be a '
                             'positive finite number of seconds')
    eigenvalues = plant_eigenvalues(model, x, u)
    limiting, skipped = split_eigenvalues(eigenvalues)
    max_step, eigenvalue = _tightest(integrator, limiting)
    report = StabilityReport(
        model=model.name, integrator=integrator.name, step_size=step_size,
        stable=step_size <= max_step, max_step=max_step, margin=max_step / step_size,
        eigenvalues=limiting, skipped=skipped, limiting_eigenvalue=eigenvalue)
    if not report.stable and not allow_unstable:
        raise StabilityError(report.message)
    return report
