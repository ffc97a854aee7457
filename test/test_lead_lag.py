"""Tests of the lead-lag controller against scipy.signal and the analytic step response."""

import math

from dynsim_ros.control import LeadLag, make_controller
from dynsim_ros.params.spec import ParameterError
import numpy as np
import pytest
from scipy import signal


def step_commands(controller, n, size=1.0):
    """Return the commands for an error step of ``size`` (setpoint step, y = 0)."""
    return np.array([controller.update(size, 0.0) for _ in range(n)])


@pytest.mark.parametrize('tau1, tau2', [(2.0, 0.5), (0.3, 1.5), (0.0, 0.8)])
def test_zoh_matches_scipy_dlsim(tau1, tau2):
    """ZOH lead-lag equals scipy's ZOH discretisation simulated with dlsim."""
    kc, t, n = 1.7, 0.05, 200
    ctrl = LeadLag(gain=kc, lead_time_constant=tau1, lag_time_constant=tau2, sample_time=t)
    numerator = [kc * tau1, kc] if tau1 else [kc]
    num, den, _ = signal.cont2discrete((numerator, [tau2, 1.0]), t, method='zoh')
    _, expected = signal.dlsim((np.trim_zeros(num[0], 'f'), den, t), np.full(n, 0.8))
    assert step_commands(ctrl, n, 0.8) == pytest.approx(expected[:, 0], abs=1e-12)


@pytest.mark.parametrize('tau1, tau2', [(2.0, 0.5), (0.3, 1.5)])
def test_tustin_matches_scipy_bilinear(tau1, tau2):
    """Tustin lead-lag equals scipy.signal.bilinear of the same transfer function."""
    kc, t, n = 0.6, 0.1, 100
    ctrl = LeadLag(gain=kc, lead_time_constant=tau1, lag_time_constant=tau2, sample_time=t,
                   discretization='tustin')
    b, a = signal.bilinear([kc * tau1, kc], [tau2, 1.0], fs=1.0 / t)
    errors = np.sin(0.3 * np.arange(n)) + 0.5
    commands = [ctrl.update(e, 0.0) for e in errors]
    assert commands == pytest.approx(signal.lfilter(b, a, errors), abs=1e-12)


@pytest.mark.parametrize('method', ['zoh', 'tustin'])
def test_small_sample_time_matches_continuous_step(method):
    """At T = 1 ms the step response is u(t) = Kc (1 - (1 - tau1/tau2) exp(-t/tau2))."""
    kc, tau1, tau2, t = 2.0, 1.5, 0.4, 1e-3
    ctrl = LeadLag(gain=kc, lead_time_constant=tau1, lag_time_constant=tau2, sample_time=t,
                   discretization=method)
    times = np.arange(3000) * t
    exact = kc * (1.0 - (1.0 - tau1 / tau2) * np.exp(-times / tau2))
    commands = step_commands(ctrl, times.size)
    # ZOH is exact at the samples for a held step; Tustin is off by O(T/tau2) at the
    # start (its first sample is Kc (2 tau1 + T) / (2 tau2 + T), not Kc tau1 / tau2).
    assert commands == pytest.approx(exact, abs=1e-9 if method == 'zoh' else 1e-2)


def test_acts_on_the_error_and_clamps():
    """The input is setpoint - measurement; the output stays within the limits."""
    ctrl = LeadLag(gain=3.0, lead_time_constant=0.0, lag_time_constant=1.0, sample_time=0.5,
                   output_min=-0.5, output_max=0.5)
    a = math.exp(-0.5)
    assert ctrl.update(2.0, 1.0) == 0.0  # the lag starts at rest: v[0] = 0
    assert ctrl.update(2.0, 1.0) == pytest.approx(min(3.0 * (1.0 - a), 0.5))
    assert ctrl.saturated
    assert ctrl.update(1.0, 1.0) == pytest.approx(0.5)


def test_retune_keeps_the_lag_state():
    """A gain change scales the output at once; the lagged error is kept."""
    ctrl = LeadLag(gain=1.0, lag_time_constant=1.0, sample_time=0.1)
    for _ in range(10):
        before = ctrl.update(1.0, 0.0)
    ctrl.retune(gain=2.0)
    a = math.exp(-0.1)
    assert before == pytest.approx(1.0 - a ** 9)
    assert ctrl.update(1.0, 0.0) == pytest.approx(2.0 * (1.0 - a ** 10))


def test_bad_parameters_are_named():
    """A zero lag time constant or an unknown method is refused with the allowed values."""
    with pytest.raises(ParameterError, match=r"'lag_time_constant' = 0.0 .* > 0 \[s\]"):
        make_controller('lead_lag', {'lag_time_constant': 0.0})
    with pytest.raises(ParameterError, match="one of 'zoh', 'tustin'"):
        make_controller('lead_lag', {'discretization': 'euler'})
