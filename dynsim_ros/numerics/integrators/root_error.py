"""
Characteristic-root error: how far a fixed-step method moves a plant's eigenvalues.

One frame of a method on ``x' = lambda x`` multiplies the state by the
principal root ``zeta`` of its characteristic polynomial in ``z = lambda h``
(the polynomial of :mod:`dynsim_ros.numerics.integrators.stability`); the
principal root is the one that tends to ``exp(z)`` as ``h -> 0``, followed
continuously from ``z = 0``.  The simulation then behaves like the
continuous system with ``lambda* = ln(zeta) / h`` (the logarithm continued
along the same path, so a rotation of more than half a turn per frame is
counted whole), and the characteristic-root error is
``e = (lambda* - lambda) / lambda``.  For an oscillatory mode the natural
frequency error is ``|lambda*| / |lambda| - 1`` and the damping-ratio error
``zeta_d* - zeta_d`` (absolute), ``zeta_d = -Re(lambda) / |lambda|``.

Eigenvalues at zero (a pure integrator) have no fractional error; they are
split off as the stability check does, with its ``NEUTRAL_RTOL``.

The input error is measured rather than derived: the method and the input
policy themselves integrate ``x' = u`` for a sinusoid ``u`` of ``theta``
radians per frame, and one steady-state frame's increment is divided by the
exact integral over that frame.  Its modulus is the gain and its argument
the phase the input path adds (``hold`` with a frame-start method lags by
about ``theta / 2``, ``delay`` by a further ``theta``).
"""

from dataclasses import dataclass
import functools
import math

from dynsim_ros.models.base import Model
from dynsim_ros.numerics.integrators.stability import (
    GRID_POINTS, max_stable_step, NEUTRAL_RTOL, plant_eigenvalues, roots, Z_MIN)
from dynsim_ros.numerics.policies import make_policy, PolicyError
from dynsim_ros.numerics.simulation import Simulation
import numpy as np

#: Points of the path from ``z = 0`` along which the principal root is followed:
#: a logarithmic start, then at least this many evenly spaced points per unit of ``|z|``.
PATH_START_POINTS = 24
PATH_POINTS_PER_UNIT = 400
PATH_MAX_POINTS = 40000
#: Below this ``|z|`` the root error is summed from its Taylor series, whose
#: ``SERIES_TERMS`` coefficients come from the principal root on ``|z| = SERIES_RADIUS``.
SERIES_LIMIT = 0.05
SERIES_RADIUS = 0.1
SERIES_TERMS = 64
#: A ray of ``z`` whose error stays within the target up to this ``|z|`` is unlimited.
Z_ERROR_MAX = 100.0
#: Frames run before the input error is measured (AB-4's starter and the
#: quadratic extrapolation's history are over by then).
INPUT_SETTLE_FRAMES = 5
#: Scan of ``theta`` (radians per frame) for the input-limited step: a
#: logarithmic grid from ``THETA_MIN`` to pi, then evenly refined about the crossing.
THETA_MIN = 1e-6
THETA_POINTS = 64
THETA_PASSES = 5


def split_zero(eigenvalues):
    """Return ``(nonzero, zero)``: eigenvalues with ``|lambda|`` above ``NEUTRAL_RTOL`` scale."""
    eigenvalues = [complex(e) for e in np.atleast_1d(np.asarray(eigenvalues, dtype=complex))]
    scale = max((abs(e) for e in eigenvalues), default=0.0)
    nonzero = tuple(e for e in eigenvalues if abs(e) > NEUTRAL_RTOL * scale)
    zero = tuple(e for e in eigenvalues if abs(e) <= NEUTRAL_RTOL * scale)
    return nonzero, zero


def one_of_each_pair(eigenvalues):
    """Return the eigenvalues without those with ``Im < 0`` whose conjugate is there."""
    return tuple(e for e in eigenvalues
                 if not (e.imag < 0.0 and e.conjugate() in eigenvalues))


def _follow(integrator, path, zeta, log):
    """
    Follow the principal root along ``path`` from a known root.

    Parameters
    ----------
    integrator : dynsim_ros.numerics.integrators.base.Integrator
        The method.
    path : numpy.ndarray
        Shape ``(P, N)``: ``P`` paths of ``N`` values of ``z``.
    zeta, log : numpy.ndarray
        Shape ``(P,)``: the principal root and its continued logarithm just
        before each path's first point.

    Returns
    -------
    tuple of numpy.ndarray
        ``(zeta, log)`` of shape ``(P, N)``: at each point the root nearest
        the previous one, and its logarithm with the angle unwrapped.

    """
    p, n = path.shape
    all_roots = roots(integrator, path.reshape(-1)).reshape(p, n, -1)
    if all_roots.shape[-1] == 1:
        zetas = all_roots[..., 0]
    else:
        zetas = np.empty((p, n), dtype=complex)
        rows = np.arange(p)
        for k in range(n):
            candidates = all_roots[:, k, :]
            zeta = candidates[rows, np.argmin(np.abs(candidates - zeta[:, None]), axis=1)]
            zetas[:, k] = zeta
    angles = np.unwrap(np.concatenate([log.imag[:, None], np.angle(zetas)], axis=1), axis=1)
    with np.errstate(divide='ignore'):
        return zetas, np.log(np.abs(zetas)) + 1j * angles[:, 1:]


def principal_root(integrator, z):
    """
    Return ``(zeta, ln_zeta)``: the principal root and its continued logarithm.

    Parameters
    ----------
    integrator : dynsim_ros.numerics.integrators.base.Integrator
        The method.
    z : array_like of complex
        Values of ``lambda h``.

    Returns
    -------
    tuple of numpy.ndarray
        The root followed from ``zeta = 1`` at ``z = 0`` along the segment to
        each ``z``, and ``ln(zeta)`` continued along it (``lambda* h``).

    """
    z = np.atleast_1d(np.asarray(z, dtype=complex))
    size = float(np.max(np.abs(z), initial=0.0))
    linear = int(min(PATH_MAX_POINTS, max(PATH_POINTS_PER_UNIT, size * PATH_POINTS_PER_UNIT)))
    s = np.concatenate([np.geomspace(1e-6, 1e-2, PATH_START_POINTS, endpoint=False),
                        np.linspace(1e-2, 1.0, linear)])
    ones = np.ones(len(z), dtype=complex)
    zeta, log = _follow(integrator, z[:, None] * s[None, :], ones, np.zeros_like(ones))
    return zeta[:, -1], log[:, -1]


@functools.lru_cache(maxsize=None)
def _series(cls):
    """
    Return the Taylor coefficients of ``e(z)`` of the method ``cls``, lowest power first.

    They are the discrete Fourier transform of ``e`` on the circle ``|z| =
    SERIES_RADIUS``; those below the method's order are zero by definition
    of the order (``zeta = exp(z) + O(z^(p+1))``) and are set so.
    """
    integrator = cls()
    circle = SERIES_RADIUS * np.exp(2j * math.pi * np.arange(SERIES_TERMS) / SERIES_TERMS)
    values = principal_root(integrator, circle)[1] / circle - 1.0
    coefficients = np.fft.fft(values) / SERIES_TERMS / SERIES_RADIUS ** np.arange(SERIES_TERMS)
    coefficients[:min(int(integrator.order), SERIES_TERMS)] = 0.0
    return coefficients[:SERIES_TERMS // 2]


def _errors(integrator, z, log):
    """Return ``e = log / z - 1``, summed from its series where ``|z| <= SERIES_LIMIT``."""
    with np.errstate(invalid='ignore', divide='ignore'):
        e = log / z - 1.0
    small = np.abs(z) <= SERIES_LIMIT
    if small.any():
        e = np.where(small, np.polyval(_series(type(integrator))[::-1], z), e)
    return e


def root_error(integrator, z):
    """
    Return ``e = (lambda* - lambda) / lambda`` for each ``z = lambda h`` (complex).

    ``z`` must be nonzero.  Where ``|z| <= SERIES_LIMIT`` ``e`` is summed
    from its Taylor series: ``ln(zeta) / z - 1`` would lose the digits of an
    error far below the rounding of ``zeta`` (``1e-16 / |z|``).
    """
    z = np.atleast_1d(np.asarray(z, dtype=complex))
    if math.isinf(integrator.order):
        return np.zeros(len(z), dtype=complex)
    return _errors(integrator, z, principal_root(integrator, z)[1])


@dataclass(frozen=True)
class ModeError:
    """
    The characteristic-root error of one eigenvalue (one per conjugate pair).

    Attributes
    ----------
    eigenvalue : complex
        ``lambda`` [1/s]; of a pair, the one with ``Im > 0``.
    simulated : complex
        ``lambda* = ln(zeta) / h`` [1/s].
    error : complex
        ``e = (lambda* - lambda) / lambda``.
    frequency_error, damping_error : float or None
        Of an oscillatory mode: ``|lambda*| / |lambda| - 1`` and
        ``zeta_d* - zeta_d``; None for a real eigenvalue.

    """

    eigenvalue: complex
    simulated: complex
    error: complex
    frequency_error: float = None
    damping_error: float = None

    @property
    def magnitude(self):
        """Return ``|e|``."""
        return abs(self.error)


def mode_errors(integrator, eigenvalues, step_size):
    """
    Return a :class:`ModeError` for each nonzero eigenvalue (one per pair) at ``step_size``.

    Eigenvalues at zero (see :func:`split_zero`) are left out.  A method of
    infinite order (``zoh``: ``zeta = exp(z)``) has no error: ``lambda* =
    lambda`` exactly, not within rounding.
    """
    modes = one_of_each_pair(split_zero(eigenvalues)[0])
    if not modes:
        return []
    lam = np.array(modes, dtype=complex)
    errors = root_error(integrator, lam * step_size)
    result = []
    for lam, error in zip(modes, errors):
        error = complex(error)
        frequency = damping = None
        if lam.imag != 0.0:
            # |1 + e| - 1 and zeta_d* - zeta_d, written without the cancellation
            # of subtracting nearly equal numbers (e may be far below 1e-16).
            scale = abs(1.0 + error)
            frequency = (2.0 * error.real + abs(error) ** 2) / (scale + 1.0)
            damping = (lam.real * frequency - (lam * error).real) / (abs(lam) * scale)
        result.append(ModeError(lam, lam * (1.0 + error), error, frequency, damping))
    return result


def worst_error(integrator, eigenvalues, step_size):
    """Return the :class:`ModeError` with the largest ``|e|``, or None without a nonzero mode."""
    return max(mode_errors(integrator, eigenvalues, step_size),
               key=lambda m: m.magnitude, default=None)


def _ray_error_limit(integrator, direction, target, r_end):
    """
    Return the largest ``r`` with ``|e(r' direction)| <= target`` for all ``r' <= r``.

    The ray is scanned up to ``r_end`` (logarithmically to 1, then evenly);
    ``math.inf`` when the error stays within the target that far.
    """
    r = np.geomspace(Z_MIN, 1.0, GRID_POINTS // 4)
    if r_end > 1.0:
        r = np.concatenate([r, np.linspace(1.0, r_end, 1 + int(
            math.ceil((r_end - 1.0) * PATH_POINTS_PER_UNIT)))[1:]])
    path = (r * direction)[None, :]
    ones = np.ones(1, dtype=complex)
    zeta, log = _follow(integrator, path, ones, np.zeros_like(ones))
    with np.errstate(invalid='ignore'):
        above = ~(np.abs(_errors(integrator, path[0], log[0])) <= target)  # NaN: above
    if not above.any():
        return math.inf
    i = int(np.argmax(above))
    if i == 0:
        return 0.0
    low, high = r[i - 1], r[i]
    start = (zeta[:, i - 1], log[:, i - 1])
    while high - low > 1e-13 * high:
        middle = 0.5 * (low + high)
        z = middle * direction
        m_log = _follow(integrator, np.array([[z]]), *start)[1][0, 0]
        if not abs(_errors(integrator, np.array([z]), np.array([m_log]))[0]) <= target:
            high = middle
        else:
            low = middle
    return float(low)


def target_step(integrator, eigenvalues, target):
    """
    Return the largest step [s] keeping ``|e| <= target`` for every nonzero eigenvalue.

    It is the largest ``h`` such that every step in ``(0, h]`` meets the
    target, and never more than the largest stable step (a lightly damped
    mode can keep a small ``|e|`` beyond it).  ``math.inf`` when nothing
    limits it up to ``|lambda| h = Z_ERROR_MAX`` (``zoh``, whose error is
    zero; a plant with no nonzero eigenvalue).
    """
    best = max_stable_step(integrator, eigenvalues)
    if math.isinf(integrator.order):
        return best
    for e in one_of_each_pair(split_zero(eigenvalues)[0]):
        r_end = min(Z_ERROR_MAX, best * abs(e) * (1.0 + 1e-9))
        best = min(best, _ray_error_limit(integrator, e / abs(e), target, r_end) / abs(e))
    return best


class PureIntegrator(Model):
    """
    ``x' = u``: for each of ``n`` frequencies the real and imaginary part of an integral.

    States and inputs are ``re0, im0, re1, im1, ...``.
    """

    name = 'pure_integrator'
    linear = True

    def __init__(self, n=1):
        super().__init__()
        self.state_names = tuple(f'{part}{k}' for k in range(n) for part in ('re', 'im'))
        self.input_names = self.output_names = self.state_names

    def f(self, t, x, u):
        """Return ``u``."""
        return np.array(u, dtype=float)

    def g(self, t, x, u):
        """Return ``x``."""
        return np.array(x, dtype=float)

    def initial_state(self):
        """Return zeros."""
        return np.zeros(len(self.state_names))

    def matrices(self):
        """Return ``A = 0, B = I, C = I, D = 0``."""
        n = len(self.state_names)
        return np.zeros((n, n)), np.eye(n), np.eye(n), np.zeros((n, n))


def input_error(integrator, policy, theta):
    """
    Return the complex gain of the input path at ``theta`` radians per frame.

    Parameters
    ----------
    integrator : dynsim_ros.numerics.integrators.base.Integrator
        The method (it is reset and used).
    policy : str
        Input policy name.
    theta : float or array_like
        ``omega h``: the input's angular frequency times the step.

    Returns
    -------
    complex, numpy.ndarray or None
        For each ``theta``, a steady-state frame's increment of ``x' = u`` for
        ``u = exp(j theta t / h)`` divided by the exact one; 1 is no error.
        None when the policy cannot serve the method.

    """
    thetas = np.atleast_1d(np.asarray(theta, dtype=float))

    def u(t):
        return np.column_stack([np.cos(thetas * t), np.sin(thetas * t)]).reshape(-1)

    try:
        sim = Simulation(PureIntegrator(len(thetas)), integrator, make_policy(policy, u), 1.0)
    except PolicyError:
        return None
    for _ in range(INPUT_SETTLE_FRAMES):
        sim.advance(lambda c: u(sim.t + c))
    before = sim.x[0::2] + 1j * sim.x[1::2]
    n = sim.n
    sim.advance(lambda c: u(sim.t + c))
    increment = sim.x[0::2] + 1j * sim.x[1::2] - before
    exact = np.exp(1j * thetas * n) * (np.expm1(1j * thetas) / (1j * thetas))
    gain = increment / exact
    return complex(gain[0]) if np.ndim(theta) == 0 else gain


def input_limited_step(integrator, policy, bandwidth, target):
    """
    Return the largest step [s] with ``|G - 1| <= target`` for the input at ``bandwidth`` [Hz].

    ``G`` is :func:`input_error`; the scan goes up to half a turn per frame
    (the Nyquist frequency), on a grid refined ``THETA_PASSES`` times about
    the first crossing.  Returns None when the policy cannot serve the
    method, the Nyquist step when the error stays within the target up to there.
    """
    omega = 2.0 * math.pi * bandwidth
    grid = np.geomspace(THETA_MIN, math.pi, THETA_POINTS)
    low = 0.0
    for _ in range(THETA_PASSES):
        gain = input_error(integrator, policy, grid)
        if gain is None:
            return None
        above = ~(np.abs(gain - 1.0) <= target)
        if not above.any():
            return grid[-1] / omega
        i = int(np.argmax(above))
        low = grid[i - 1] if i else low
        grid = np.linspace(low, grid[i], THETA_POINTS + 1)[1:]
    return low / omega


@dataclass(frozen=True)
class RootErrorReport:
    """
    The characteristic-root error of one method at one step on one plant.

    Attributes
    ----------
    step_size : float
        The step [s].
    worst : ModeError or None
        The mode with the largest ``|e|``; None without a nonzero eigenvalue.
    modes : tuple of ModeError
        Every nonzero mode (one per conjugate pair).
    zero : tuple of complex
        The eigenvalues at zero, skipped.

    """

    step_size: float
    worst: object
    modes: tuple
    zero: tuple

    @property
    def root_error(self):
        """Return the worst ``|e|``, or None without a nonzero eigenvalue."""
        return None if self.worst is None else self.worst.magnitude


def plant_root_error(model, integrator, step_size, x=None, u=None):
    """
    Return the :class:`RootErrorReport` of ``integrator`` on ``model`` at ``step_size``.

    A nonlinear model is linearised about ``(x, u)`` as by
    :func:`dynsim_ros.numerics.integrators.stability.check_step`.
    """
    eigenvalues = plant_eigenvalues(model, x, u)
    modes = tuple(mode_errors(integrator, eigenvalues, step_size))
    worst = max(modes, key=lambda m: m.magnitude, default=None)
    return RootErrorReport(float(step_size), worst, modes, split_zero(eigenvalues)[1])
