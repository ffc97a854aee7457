"""
A general linear controller given as a transfer function of the error.

Continuous form (``discretization`` = ``tustin``, ``zoh`` or
``backward_euler``): ``numerator`` and ``denominator`` are the coefficients
of ``C(s) = N(s) / D(s)`` in descending powers of s, for example
``[2.0, 1.0]`` / ``[0.5, 1.0]`` is ``(2 s + 1) / (0.5 s + 1)``.  C must be
proper (degree of N <= degree of D).  It is discretised at ``sample_time``
with :func:`scipy.signal.cont2discrete`: ``tustin`` is the bilinear
transform, ``zoh`` the exact discretisation for an error held over each
sample, ``backward_euler`` the substitution ``s = (1 - z^-1) / T``.

Discrete form (``discretization`` = ``discrete``): ``numerator`` and
``denominator`` are the coefficients ``b0, b1, ...`` and ``a0, a1, ...`` of
``C(z) = (b0 + b1 z^-1 + ...) / (a0 + a1 z^-1 + ...)``; ``a0`` must be
non-zero (otherwise the controller would need future errors).

Either way the controller runs the difference equation (direct form I, on
the error e = setpoint - measurement)::

    u[n] = (b0 e[n] + b1 e[n-1] + ... - a1 u[n-1] - ...) / a0

from a zero initial state.  The command is clamped to ``[output_min,
output_max]``; the difference equation keeps its unclamped values (no
anti-windup: use ``pid`` for integral action under limits).  A retune keeps
the past errors and outputs, so new coefficients act on the same history.
"""

import warnings

from dynsim_ros.control.base import COMMON_PARAMETERS, Controller
from dynsim_ros.params.spec import Param, ParameterError
import numpy as np

METHODS = ('tustin', 'zoh', 'backward_euler', 'discrete')
_SCIPY_METHOD = {'tustin': 'bilinear', 'zoh': 'zoh', 'backward_euler': 'backward_diff'}


def _strip(coefficients):
    """Return the coefficients without leading zeros (``[0.0]`` if all are zero)."""
    values = list(coefficients)
    while len(values) > 1 and values[0] == 0.0:
        values.pop(0)
    return values


def discretize(numerator, denominator, sample_time, method):
    """
    Return ``(b, a)``: the difference equation's coefficients in powers of z^-1.

    ``a[0]`` is 1.  See the module docstring for the forms and methods.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For an empty or zero denominator, an improper continuous transfer
        function or a discrete one with ``a0 = 0``.

    """
    if method not in METHODS:
        raise ParameterError('discretization', method, 'one of ' + ', '.join(METHODS))
    if not numerator:
        raise ParameterError('numerator', list(numerator), 'a non-empty list of finite numbers')
    if not denominator or not any(denominator):
        raise ParameterError('denominator', list(denominator),
                             'a non-empty list of finite numbers, not all zero')
    if method == 'discrete':
        if denominator[0] == 0.0:
            raise ParameterError(
                'denominator', list(denominator),
                'a first coefficient a0 (of z^0) that is not zero: with a0 = 0 the controller '
                'would need future errors')
        b = np.asarray(numerator, float) / denominator[0]
        a = np.asarray(denominator, float) / denominator[0]
        return b, a
    num, den = _strip(numerator), _strip(denominator)
    if len(num) > len(den):
        raise ParameterError(
            'numerator', list(numerator),
            f'a polynomial in s of degree <= {len(den) - 1}, the degree of the denominator '
            '(the transfer function must be proper)')
    if len(den) == 1:
        return np.array([num[0] / den[0]]), np.array([1.0])
    # scipy.signal takes about a second to import: only continuous forms need it.
    from scipy.signal import BadCoefficients, cont2discrete
    with warnings.catch_warnings():
        # A ZOH numerator's leading coefficient is often (nearly) zero: harmless here.
        warnings.simplefilter('ignore', BadCoefficients)
        numd, dend, _ = cont2discrete((num, den), sample_time, method=_SCIPY_METHOD[method])
    numd = np.atleast_2d(numd)[0]
    return np.asarray(numd, float) / dend[0], np.asarray(dend, float) / dend[0]


class TransferFunction(Controller):
    """Linear controller C(s) or C(z^-1) acting on the error; see the module docstring."""

    name = 'transfer_function'
    parameters = COMMON_PARAMETERS + (
        Param('numerator', (1.0,), 'Numerator coefficients (descending powers of s, or z^-1 '
              "for 'discrete')", kind='float_list'),
        Param('denominator', (1.0,), 'Denominator coefficients (descending powers of s, or '
              "z^-1 for 'discrete')", kind='float_list'),
        Param('discretization', 'tustin',
              "How the continuous transfer function is discretised ('discrete': the "
              'coefficients are already discrete)', kind='str', choices=METHODS),
    )

    @classmethod
    def design(cls, params):
        """Return ``(b, a)`` of the difference equation for ``params``."""
        return discretize(params['numerator'], params['denominator'], params['sample_time'],
                          params['discretization'])

    def reset(self):
        """Set the past errors and outputs to zero."""
        super().reset()
        b, a = self._design
        self._e = [0.0] * max(len(b) - 1, 1)
        self._u = [0.0] * max(len(a) - 1, 1)

    @property
    def coefficients(self):
        """Return ``(b, a)``: the discrete coefficients in powers of z^-1, a[0] = 1."""
        return self._design

    def _step(self, setpoint, measurement):
        """Compute one sample's command and shift the histories."""
        b, a = self._design
        e = setpoint - measurement
        u = float(b[0] * e + np.dot(b[1:], self._e[:len(b) - 1])
                  - np.dot(a[1:], self._u[:len(a) - 1]))
        self._e = [e] + self._e[:-1]
        self._u = [u] + self._u[:-1]
        return self.clamp(u)

    def _retuned(self, old_params, old_design):
        """Fit the histories to the new orders, padding with the oldest values."""
        b, a = self._design
        self._e = _resize(self._e, max(len(b) - 1, 1))
        self._u = _resize(self._u, max(len(a) - 1, 1))


def _resize(history, length):
    """Return ``history`` cut or extended (with its oldest value) to ``length``."""
    if len(history) >= length:
        return history[:length]
    return history + [history[-1]] * (length - len(history))
