"""Tests of the discrete 2-DOF PID: its terms, anti-windup, setpoint weights, retune."""

import math

from dynsim_ros.control import make_controller, PID
from dynsim_ros.params.spec import ParameterError
import pytest


def run(controller, setpoints, measurements):
    """Return the commands of ``controller`` for sequences of r and y."""
    return [controller.update(r, y) for r, y in zip(setpoints, measurements)]


def closed_loop(controller, setpoint, n, tau=1.0, gain=1.0):
    """
    Simulate the controller on the first-order plant ``tau y' + y = gain u``.

    The plant update is its exact zero-order-hold solution over one sample,
    ``y[n+1] = a y[n] + gain (1 - a) u[n]`` with ``a = exp(-T / tau)``.
    Return the lists of outputs and commands.
    """
    a = math.exp(-controller.sample_time / tau)
    y, ys, us = 0.0, [], []
    for _ in range(n):
        u = controller.update(setpoint, y)
        ys.append(y)
        us.append(u)
        y = a * y + gain * (1.0 - a) * u
    return ys, us


def test_proportional_term_with_setpoint_weight():
    """P = kp (b r - y) on every sample, by the formula."""
    pid = PID(kp=2.0, setpoint_weight_p=0.25, sample_time=0.1)
    commands = run(pid, [1.0, 1.0, 3.0], [0.0, 0.5, 1.0])
    assert commands == pytest.approx([2.0 * 0.25, 2.0 * (0.25 - 0.5), 2.0 * (0.75 - 1.0)])


def test_integral_term_is_backward_euler():
    """I[n] = ki T (e[0] + ... + e[n]): the integral acts on the first sample already."""
    pid = PID(kp=0.0, ki=0.5, sample_time=0.1)
    errors = [1.0, 1.0, -2.0, 0.5]
    commands = run(pid, errors, [0.0] * 4)
    expected, total = [], 0.0
    for e in errors:
        total += 0.5 * 0.1 * e
        expected.append(total)
    assert commands == pytest.approx(expected)
    assert pid.integral == pytest.approx(total)


def test_filtered_derivative_of_a_measurement_ramp():
    """
    D on a ramp y = t through the filter: D[n] = -kd (1 - alpha^n).

    With w = -y the backward-difference filter is df[n] = alpha df[n-1] -
    T / (Tf + T) for n >= 1 (df[0] = 0), alpha = Tf / (Tf + T); the geometric
    sum is df[n] = -(1 - alpha^n).
    """
    t, tf, kd = 0.1, 0.2, 0.3
    pid = PID(kp=0.0, kd=kd, derivative_time_constant=tf, sample_time=t)
    n = 12
    commands = run(pid, [0.0] * n, [k * t for k in range(n)])
    alpha = tf / (tf + t)
    assert commands == pytest.approx([-kd * (1.0 - alpha ** k) for k in range(n)], abs=1e-12)


def test_unfiltered_derivative_is_the_backward_difference():
    """With Tf = 0, D = -kd (y[n] - y[n-1]) / T; no kick on the first sample."""
    pid = PID(kp=0.0, kd=0.5, sample_time=0.05)
    ys = [1.0, 1.2, 1.1, 1.1]
    commands = run(pid, [0.0] * 4, ys)
    expected = [0.0] + [-0.5 * (ys[k] - ys[k - 1]) / 0.05 for k in range(1, 4)]
    assert commands == pytest.approx(expected)


def _setpoint_step_jump(**gains):
    """Return u[5] - u[4] for a unit setpoint step at sample 5 (y held at 0.5)."""
    pid = PID(sample_time=0.1, **gains)
    commands = run(pid, [0.0] * 5 + [1.0] * 3, [0.5] * 8)
    return commands[5] - commands[4]


def test_setpoint_weight_zero_gives_no_proportional_kick():
    """With b = 0 the command's jump at a setpoint step is only the I increment."""
    kp, ki, t = 3.0, 2.0, 0.1
    jump = _setpoint_step_jump(kp=kp, ki=ki, setpoint_weight_p=0.0)
    # The integrator's increment on the step sample is ki T e[5], e[5] = 1 - 0.5.
    assert jump == pytest.approx(ki * t * 0.5)
    full = _setpoint_step_jump(kp=kp, ki=ki, setpoint_weight_p=1.0)
    assert full == pytest.approx(kp * 1.0 + ki * t * 0.5)


def test_derivative_on_measurement_gives_no_derivative_kick():
    """With c = 0 a setpoint step gives no D kick; with c = 1 it gives kd / (Tf + T)."""
    kd, tf, t = 0.4, 0.05, 0.1
    on_measurement = _setpoint_step_jump(kp=0.0, kd=kd, derivative_time_constant=tf)
    assert on_measurement == pytest.approx(0.0, abs=1e-15)
    on_error = _setpoint_step_jump(kp=0.0, kd=kd, derivative_time_constant=tf,
                                   setpoint_weight_d=1.0)
    assert on_error == pytest.approx(kd / (tf + t))


def _overshoot(anti_windup, **extra):
    """Return (overshoot, final output, commands) of a saturating PI step response."""
    pid = PID(kp=2.0, ki=4.0, output_min=0.0, output_max=1.2, sample_time=0.01,
              anti_windup=anti_windup, **extra)
    ys, us = closed_loop(pid, 1.0, 1500)
    return max(ys) - 1.0, ys[-1], us


def test_anti_windup_recovers_without_windup_overshoot():
    """Back-calculation and conditional integration overshoot far less than no protection."""
    wound, final_wound, us = _overshoot('none')
    assert max(us) == pytest.approx(1.2)  # the run really saturates
    assert wound > 0.15
    for method, extra in (('back_calculation', {}),
                          ('back_calculation', {'tracking_time_constant': 0.5}),
                          ('conditional', {})):
        over, final, _ = _overshoot(method, **extra)
        assert over < wound / 3.0, (method, extra, over, wound)
        assert final == pytest.approx(1.0, abs=1e-3)
    assert final_wound == pytest.approx(1.0, abs=1e-2)


def test_back_calculation_with_zero_tracking_holds_output_at_limit():
    """With Tt = 0 the unsaturated P + I + D equals the limit while saturated."""
    pid = PID(kp=2.0, ki=4.0, output_max=1.2, sample_time=0.01)
    command = pid.update(1.0, 0.0)
    assert command == 1.2 and pid.saturated
    assert pid.integral == pytest.approx(1.2 - 2.0)
    pid.update(0.7, 0.65)  # error 0.05: P = 0.1, I from -0.8 on: out of saturation at once
    assert not pid.saturated


def test_back_calculation_follows_its_equation_for_positive_tracking():
    """
    Tt > 0: I[n] (1 + T/Tt) = I[n-1] + ki T e + (T/Tt) (u_lim - P - D) while clamped.

    Checked sample by sample with a derivative term present, then in steady
    saturation, where the equation's fixed point is the continuous
    back-calculation's ``v - u_lim = ki e Tt``.
    """
    kp, ki, kd, t, tt, high = 2.0, 4.0, 0.1, 0.01, 0.5, 1.2
    pid = PID(kp=kp, ki=ki, kd=kd, output_max=high, sample_time=t,
              tracking_time_constant=tt)
    k = t / tt
    integral, y_prev = 0.0, None
    for y in (0.0, 0.02, 0.05, 0.04, 0.08):
        command = pid.update(1.0, y)
        p, e = kp * (1.0 - y), 1.0 - y
        d = 0.0 if y_prev is None else kd * (-(y - y_prev)) / t
        integral = (integral + ki * t * e + k * (high - p - d)) / (1.0 + k)
        assert pid.saturated and command == high
        assert pid.integral == pytest.approx(integral, rel=1e-12, abs=1e-15)
        assert pid.integral != pytest.approx(high - p - d)  # not the Tt = 0 branch
        y_prev = y
    for _ in range(3000):  # 60 Tt at a constant error e = 1 - 0.08
        pid.update(1.0, 0.08)
    e = 0.92
    v = kp * e + pid.integral
    assert v - high == pytest.approx(ki * e * tt, rel=1e-9)


def test_saturation_flag_and_limits():
    """The command stays within the limits and ``saturated`` says when it was clamped."""
    pid = PID(kp=10.0, output_min=-1.0, output_max=2.0, sample_time=0.1)
    assert pid.update(1.0, 0.0) == 2.0 and pid.saturated
    assert pid.update(-1.0, 0.0) == -1.0 and pid.saturated
    assert pid.update(0.05, 0.0) == pytest.approx(0.5) and not pid.saturated


def test_bumpless_retune_with_frozen_inputs():
    """After a gain change the command moves by the I increment alone, not by a jump."""
    t, ki, e = 0.1, 0.5, 0.6
    pid = PID(kp=1.0, ki=ki, kd=0.2, derivative_time_constant=0.1, sample_time=t)
    before = run(pid, [1.0] * 5, [1.0 - e] * 5)[-1]
    pid.retune(kp=3.0, kd=0.7, setpoint_weight_p=0.5, setpoint_weight_d=1.0)
    after = pid.update(1.0, 1.0 - e)
    assert after - before == pytest.approx(ki * t * e)
    # Without the integrator shift P would jump from 1 * 0.6 to 3 * (0.5 - 0.4) = 0.3
    # and D would kick by 0.7 * (1 - 0) / (0.1 + 0.1) = 3.5 (c changed from 0 to 1).
    assert pid.params['kp'] == 3.0


def test_bumpless_retune_in_closed_loop():
    """Across a retune mid-transient the command moves as the new PI's velocity form says."""
    t = 0.01
    pid = PID(kp=1.0, ki=1.0, sample_time=t)
    a = math.exp(-t)
    y, us, es = 0.0, [], []
    for n in range(300):
        if n == 150:
            pid.retune(kp=4.0, ki=2.0)
        u = pid.update(1.0, y)
        us.append(u)
        es.append(1.0 - y)
        y = a * y + (1.0 - a) * u
    # Bumpless: u[n] - u[n-1] = kp (e[n] - e[n-1]) + ki T e[n] with the gains of sample n.
    step = us[150] - us[149]
    assert step == pytest.approx(4.0 * (es[150] - es[149]) + 2.0 * t * es[150])
    bump = (4.0 - 1.0) * es[150]  # what recomputing P with the new kp alone would add
    assert abs(step) < 0.05 * abs(bump)


def test_retune_is_all_or_nothing():
    """A refused retune leaves every parameter as it was."""
    pid = PID(kp=1.0, output_max=5.0)
    with pytest.raises(ParameterError, match='output_max'):
        pid.retune(kp=2.0, output_min=6.0)
    assert pid.params['kp'] == 1.0 and pid.params['output_min'] == -1.0e9
    with pytest.raises(ParameterError, match='read-only'):
        pid.retune(sample_time=0.5)
    with pytest.raises(ParameterError, match='unknown parameter'):
        pid.retune(gain=1.0)
    with pytest.raises(ParameterError, match="'anti_windup'"):
        pid.retune(anti_windup='clamp')


def test_reset_restores_the_initial_state():
    """After reset the controller answers as a new one."""
    pid = PID(kp=1.0, ki=2.0, kd=0.1, sample_time=0.1)
    first = run(pid, [1.0, 1.0, 1.0], [0.0, 0.2, 0.3])
    pid.reset()
    assert run(pid, [1.0, 1.0, 1.0], [0.0, 0.2, 0.3]) == first


def test_registry_builds_pid_and_names_bad_values():
    """make_controller builds the PID; bad values name parameter and allowed range."""
    pid = make_controller('pid', {'kp': 2})
    assert pid.name == pid.type == 'pid' and pid.params['kp'] == 2.0
    with pytest.raises(ParameterError, match=r"'derivative_time_constant' = -1.*>= 0"):
        make_controller('pid', {'derivative_time_constant': -1.0})
    with pytest.raises(ValueError, match='valid types: pid, lead_lag, transfer_function'):
        make_controller('pi', {})
