"""Step metrics against analytic step responses computed here independently."""

import math

from dynsim_ros.metrics import peak_abs, step_info
import numpy as np
import pytest
from scipy.optimize import brentq


def _second_order(zeta, wn):
    """Return the unit step response of ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``."""
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    phi = math.acos(zeta)

    def y(t):
        """Return the response at ``t``."""
        t = np.asarray(t, dtype=float)
        return 1.0 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta ** 2)
    return y


def test_first_order_rise_and_settling():
    """A first-order lag rises in tau ln 9 and settles (2 %) in tau ln 50."""
    tau = 1.7
    t = np.linspace(0.0, 20 * tau, 200001)
    y = 1.0 - np.exp(-t / tau)
    info = step_info(t, y, y0=0.0, yfinal=1.0)
    assert info['rise_time'] == pytest.approx(tau * math.log(9.0), rel=1e-6)
    assert info['settling_time'] == pytest.approx(tau * math.log(50.0), rel=1e-6)
    assert info['overshoot'] == 0.0
    assert info['undershoot'] == 0.0
    assert info['steady_state_error'] == pytest.approx(100 * math.exp(-20.0), abs=1e-9)
    five = step_info(t, y, settling_threshold=0.05, rise_limits=(0.05, 0.95))
    assert five['settling_time'] == pytest.approx(tau * math.log(20.0), rel=1e-6)
    assert five['rise_time'] == pytest.approx(tau * math.log(0.95 / 0.05), rel=1e-6)


def test_second_order_overshoot_peak_rise_settling():
    """Underdamped second order: overshoot exp(-pi zeta / sqrt(1 - zeta^2)), peak at pi/wd."""
    zeta, wn = 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    resp = _second_order(zeta, wn)
    t = np.linspace(0.0, 12.0, 240001)
    info = step_info(t, resp(t), y0=0.0, yfinal=1.0)
    expected_os = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert info['overshoot'] == pytest.approx(100 * expected_os, rel=1e-6)
    assert info['peak'] == pytest.approx(1 + expected_os, rel=1e-9)
    assert info['peak_time'] == pytest.approx(math.pi / wd, abs=1e-4)
    # Rise time: root-find the analytic response's 10 % and 90 % crossings (before the peak).
    t10 = brentq(lambda s: resp(s) - 0.1, 1e-9, math.pi / wd)
    t90 = brentq(lambda s: resp(s) - 0.9, 1e-9, math.pi / wd)
    assert info['rise_time'] == pytest.approx(t90 - t10, rel=1e-5)
    # Settling: the last time |y - 1| = 0.02.  The envelope exp(-zeta wn t)/sqrt(1-zeta^2)
    # reaches 0.02 at te; the last band crossing lies in the half-period before te.
    te = math.log(1 / (0.02 * math.sqrt(1 - zeta ** 2))) / (zeta * wn)
    grid = np.linspace(te - math.pi / wd, te, 20001)
    err = np.abs(resp(grid) - 1.0) - 0.02
    j = np.nonzero(err > 0)[0][-1]
    ts = brentq(lambda s: abs(resp(s) - 1.0) - 0.02, grid[j], grid[j + 1])
    assert info['settling_time'] == pytest.approx(ts, abs=1e-4)
    assert info['undershoot'] == 0.0


def test_offset_negative_step_and_setpoint_reference():
    """A downward step from an offset is judged relative to the step size and the setpoint."""
    tau = 0.5
    t = np.linspace(0.0, 10.0, 100001)
    # From 3 down towards 2.1 while the setpoint is 2: a 10 % steady-state error.
    y = 3.0 - 0.9 * (1.0 - np.exp(-t / tau))
    info = step_info(t, y, y0=3.0, yfinal=2.0)
    assert info['steady_state_error'] == pytest.approx(10.0, rel=1e-6)
    assert info['overshoot'] == 0.0
    assert math.isnan(info['settling_time'])
    # It never reaches 90 % of the step: no rise time.
    assert math.isnan(info['rise_time'])
    # 10 % to 80 % of the step is reached at tau ln(0.9/0.8) and tau ln(0.9/0.1).
    partial = step_info(t, y, y0=3.0, yfinal=2.0, rise_limits=(0.1, 0.8))
    assert partial['rise_time'] == pytest.approx(tau * math.log(0.8 / 0.1), rel=1e-5)


def test_undershoot_of_nonminimum_phase_response():
    """(1 - s)/(s + 1)^2 dips to 1 - 2 exp(-0.5) at t = 0.5 before rising."""
    t = np.linspace(0.0, 30.0, 300001)
    y = 1.0 - np.exp(-t) - 2.0 * t * np.exp(-t)
    info = step_info(t, y, y0=0.0, yfinal=1.0)
    assert info['undershoot'] == pytest.approx(100 * (2 * math.exp(-0.5) - 1), rel=1e-6)
    assert info['overshoot'] == 0.0


def test_settled_from_the_start_and_coarse_interpolation():
    """A response inside the band throughout settles at 0; crossings interpolate linearly."""
    info = step_info([0.0, 1.0, 2.0], [1.0, 1.0, 1.0], y0=0.0, yfinal=1.0)
    assert info['settling_time'] == 0.0
    ramp = step_info([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], y0=0.0, yfinal=1.0)
    assert ramp['rise_time'] == pytest.approx(0.8)
    # Outside the band at t=0 (z=0) and inside at t=1: leaves at z = 0.98 -> t = 0.98.
    assert ramp['settling_time'] == pytest.approx(0.98)


def test_peak_abs_of_a_damped_oscillation():
    """peak_abs finds the largest |y| of a signal that dips negative first."""
    t = np.linspace(0.0, 10.0, 100001)
    y = -np.exp(-0.5 * t) * np.sin(2.0 * t)
    peak, when = peak_abs(t, y)
    t_star = math.atan(2.0 / 0.5) / 2.0
    assert when == pytest.approx(t_star, abs=2e-4)
    assert peak == pytest.approx(math.exp(-0.5 * t_star) * math.sin(2 * t_star), rel=1e-7)
    peak, when = peak_abs(t + 5.0, y)
    assert when == pytest.approx(t_star, abs=2e-4)


@pytest.mark.parametrize('t, y, y0, yfinal, what', [
    ([0.0, 1.0], [0.0], None, None, 'differ in length'),
    ([0.0], [0.0], None, None, 'at least 2'),
    ([0.0, 1.0], [0.0, math.nan], None, None, 'finite'),
    ([1.0, 0.0], [0.0, 1.0], None, None, 'must not decrease'),
    ([0.0, 1.0], [1.0, 1.0], None, None, 'no step'),
])
def test_bad_input_is_a_clear_error(t, y, y0, yfinal, what):
    """Inconsistent samples raise ValueError naming the problem."""
    with pytest.raises(ValueError, match=what):
        step_info(t, y, y0=y0, yfinal=yfinal)
