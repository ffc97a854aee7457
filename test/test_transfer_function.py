"""Tests of the transfer-function controller against independent discretisations."""

from dynsim_ros.control import make_controller, TransferFunction
from dynsim_ros.params.spec import ParameterError
import numpy as np
from numpy.polynomial import polynomial as P
import pytest
from scipy import signal
from scipy.linalg import expm

# (2 s + 1) / (0.5 s^2 + 1.5 s + 1): stable, with a zero.
NUM, DEN = [2.0, 1.0], [0.5, 1.5, 1.0]
# A PI with a filtered lead: (s + 2) / (s^2 + 10 s), one integrator.
NUM_I, DEN_I = [1.0, 2.0], [1.0, 10.0, 0.0]


def commands(controller, errors):
    """Return the controller's commands for a sequence of errors (y = 0)."""
    return np.array([controller.update(e, 0.0) for e in errors])


def zoh_by_expm(num, den, t, errors):
    """Simulate the ZOH discretisation built from the matrix exponential (not cont2discrete)."""
    a, b, c, d = signal.tf2ss(num, den)
    n = a.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n:] = a * t, b * t
    e = expm(block)
    phi, gamma = e[:n, :n], e[:n, n:]
    x, out = np.zeros((n, 1)), []
    for u in errors:
        out.append((c @ x + d * u).item())
        x = phi @ x + gamma * u
    return np.array(out)


def backward_euler_by_hand(num, den, t):
    """Return (b, a) in z^-1 from s = (1 - q) / T, q = z^-1, by polynomial expansion."""
    order = len(den) - 1
    num = [0.0] * (order + 1 - len(num)) + list(num)

    def expand(coeffs):
        """Sum c_k s^(order-k) times T^order: sum c_k (1 - q)^(order-k) T^k, in powers of q."""
        total = np.zeros(1)
        for k, ck in enumerate(coeffs):
            total = P.polyadd(total, ck * t ** k * P.polypow([1.0, -1.0], order - k))
        return total
    return expand(num), expand(den)


ERRORS = np.concatenate([np.ones(40), -0.5 * np.ones(40), np.linspace(0.0, 2.0, 40)])


@pytest.mark.parametrize('num, den', [(NUM, DEN), (NUM_I, DEN_I), ([3.0], [0.2, 1.0])])
def test_zoh_matches_matrix_exponential(num, den):
    """ZOH equals the exact discretisation for held errors, computed with expm."""
    t = 0.05
    ctrl = TransferFunction(numerator=num, denominator=den, discretization='zoh',
                            sample_time=t)
    assert commands(ctrl, ERRORS) == pytest.approx(zoh_by_expm(num, den, t, ERRORS), abs=1e-9)


@pytest.mark.parametrize('num, den', [(NUM, DEN), (NUM_I, DEN_I)])
def test_tustin_matches_scipy_bilinear(num, den):
    """Tustin equals scipy.signal.bilinear simulated with dlsim."""
    t = 0.05
    ctrl = TransferFunction(numerator=num, denominator=den, discretization='tustin',
                            sample_time=t)
    b, a = signal.bilinear(num, den, fs=1.0 / t)
    _, expected = signal.dlsim((b, a, t), ERRORS)
    assert commands(ctrl, ERRORS) == pytest.approx(expected[:, 0], abs=1e-9)


@pytest.mark.parametrize('num, den', [(NUM, DEN), (NUM_I, DEN_I)])
def test_backward_euler_matches_hand_substitution(num, den):
    """Backward Euler equals the substitution s = (1 - z^-1)/T expanded by hand."""
    t = 0.05
    ctrl = TransferFunction(numerator=num, denominator=den, discretization='backward_euler',
                            sample_time=t)
    b, a = backward_euler_by_hand(num, den, t)
    assert commands(ctrl, ERRORS) == pytest.approx(signal.lfilter(b, a, ERRORS), abs=1e-9)


def test_discrete_coefficients_are_used_directly():
    """With 'discrete' the lists are b and a in z^-1, also of different lengths."""
    b, a = [0.5, 0.2, -0.1], [2.0, -1.2]
    ctrl = TransferFunction(numerator=b, denominator=a, discretization='discrete')
    assert commands(ctrl, ERRORS) == pytest.approx(signal.lfilter(b, a, ERRORS), abs=1e-12)


@pytest.mark.parametrize('method', ['tustin', 'zoh', 'backward_euler'])
def test_small_sample_time_matches_continuous_step(method):
    """At T = 1 ms every method follows scipy's continuous step response."""
    t = 1e-3
    ctrl = TransferFunction(numerator=NUM, denominator=DEN, discretization=method,
                            sample_time=t)
    times = np.arange(5000) * t
    _, expected = signal.step((NUM, DEN), T=times)
    assert commands(ctrl, np.ones(times.size)) == pytest.approx(expected, abs=1e-2)


def test_static_gain_and_output_limits():
    """A zero-order transfer function is a gain; commands are clamped."""
    ctrl = make_controller('transfer_function', {
        'numerator': [4.0], 'denominator': [2.0], 'discretization': 'zoh',
        'output_min': -1.0, 'output_max': 1.5})
    assert ctrl.coefficients[0] == pytest.approx([2.0])
    assert [ctrl.update(r, 0.0) for r in (0.5, 1.0, -3.0)] == [1.0, 1.5, -1.0]
    assert ctrl.saturated


def test_retune_applies_new_coefficients_to_the_same_history():
    """After a retune the difference equation uses the kept past errors and outputs."""
    ctrl = TransferFunction(numerator=[1.0, 0.5], denominator=[1.0, -0.5],
                            discretization='discrete')
    u0 = ctrl.update(1.0, 0.0)
    u1 = ctrl.update(2.0, 0.0)
    assert (u0, u1) == pytest.approx((1.0, 2.0 + 0.5 + 0.5))
    ctrl.retune(numerator=[2.0, 1.0])
    assert ctrl.update(1.0, 0.0) == pytest.approx(2.0 * 1.0 + 1.0 * 2.0 + 0.5 * u1)


def test_improper_and_non_causal_are_refused_with_reason():
    """An improper C(s), a zero a0 and an all-zero denominator are named errors."""
    with pytest.raises(ParameterError, match=r"'numerator'.*must be proper"):
        make_controller('transfer_function', {'numerator': [1.0, 0.0, 1.0],
                                              'denominator': [1.0, 1.0]})
    with pytest.raises(ParameterError, match=r"'denominator'.*a0"):
        make_controller('transfer_function', {'numerator': [1.0], 'denominator': [0.0, 1.0],
                                              'discretization': 'discrete'})
    with pytest.raises(ParameterError, match=r"'denominator'.*not all zero"):
        make_controller('transfer_function', {'denominator': [0.0]})
    with pytest.raises(ParameterError, match="'discretization'"):
        make_controller('transfer_function', {'discretization': 'foh'})
    # Leading zeros do not count towards the degree.
    ctrl = make_controller('transfer_function', {'numerator': [0.0, 0.0, 1.0],
                                                 'denominator': [0.0, 1.0, 1.0]})
    assert ctrl.update(1.0, 0.0) > 0.0
