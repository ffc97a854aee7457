"""
The controllers' contracts found by mutation testing (dynsim_ros.control), ROS-free.

Each expected value is worked out by hand in the comment beside it from the
formulas in the modules' docstrings; the messages are the ParameterError's
``parameter '<name>' = <value> is not allowed: <allowed>`` written out.
"""

import math

from dynsim_ros.control import controller_class, LeadLag, PID, TransferFunction
from dynsim_ros.control.transfer_function import discretize
from dynsim_ros.params.spec import ParameterError
import pytest


def _message(name, value, allowed):
    """Return a ParameterError's message, written out."""
    return f"parameter '{name}' = {value!r} is not allowed: {allowed}"


def _refused(call, *args, **kwargs):
    """Return the message of the ParameterError that ``call`` raises."""
    with pytest.raises(ParameterError) as err:
        call(*args, **kwargs)
    return str(err.value)


# --- the common interface ------------------------------------------------------------------


def test_the_output_range_must_not_be_empty():
    allowed = 'a number > output_min = 1'
    assert _refused(PID, output_min=1.0, output_max=1.0) == _message('output_max', 1.0, allowed)
    assert _refused(PID.check, {'output_min': 1.0, 'output_max': 0.5}) == _message(
        'output_max', 0.5, allowed)
    assert PID.check({'output_min': 0.0, 'output_max': 1.0}) is None
    assert _refused(TransferFunction.check, {'numerator': [1.0, 0.0, 1.0],
                                             'denominator': [1.0, 1.0]}).startswith(
        "parameter 'numerator' = [1.0, 0.0, 1.0]")


def test_update_keeps_the_command_and_reset_clears_it_and_the_flag():
    ctrl = PID(kp=2.0, output_max=1.0)
    assert ctrl.update(1.0, 0.0) == 1.0 and ctrl.command == 1.0 and ctrl.saturated
    ctrl.reset()
    assert ctrl.command == 0.0 and ctrl.saturated is False


def test_a_nan_command_is_an_error_naming_the_type():
    with pytest.raises(FloatingPointError) as err:
        PID().update(math.nan, 0.0)
    assert str(err.value) == 'pid controller produced a NaN command'


def test_a_read_only_parameter_cannot_be_retuned():
    ctrl = PID(sample_time=0.25)
    assert _refused(ctrl.retune, sample_time=0.5) == _message(
        'sample_time', 0.5, 'read-only: fixed when the controller is built')
    ctrl.retune(sample_time=0.25, kp=3.0)
    assert ctrl.params['kp'] == 3.0


def test_an_unknown_type_lists_the_types():
    with pytest.raises(ValueError) as err:
        controller_class('pd')
    assert str(err.value) == ("unknown controller type 'pd'; valid types: pid, lead_lag, "
                              'transfer_function')


# --- PID -----------------------------------------------------------------------------------


def test_a_command_on_a_limit_is_not_saturated():
    ctrl = PID(kp=1.0, output_min=-0.5, output_max=1.0)
    assert ctrl.update(1.0, 0.0) == 1.0 and ctrl.saturated is False
    assert ctrl.update(-0.5, 0.0) == -0.5 and ctrl.saturated is False


def test_back_calculation_at_the_lower_limit():
    ctrl = PID(kp=1.0, ki=1.0, sample_time=0.1, output_min=-1.0, output_max=1.0)
    # e = -2: P = -2, I = 0.1 * -2 = -0.2, v = -2.2 < -1: I = -1 - P = 1, u = -1.
    assert ctrl.update(-2.0, 0.0) == -1.0
    assert ctrl.integral == pytest.approx(1.0)


def test_back_calculation_accounts_for_the_derivative():
    ctrl = PID(kp=1.0, ki=1.0, kd=0.5, sample_time=0.5, output_min=-1.0, output_max=1.0)
    ctrl.update(0.0, 0.0)
    # y drops to -1: e = 1, P = 1; w = 0 r - y goes 0 -> 1, df = 1 / T = 2, D = 1;
    # I = 0.5 * 1 = 0.5, v = 2.5 > 1: I = 1 - P - D = -1, u = P + I + D = 1.
    assert ctrl.update(0.0, -1.0) == 1.0
    assert ctrl.integral == pytest.approx(-1.0)


def test_conditional_integration_stops_only_while_pushing_into_the_limit():
    ctrl = PID(kp=4.0, ki=1.0, sample_time=0.5, output_max=1.0, anti_windup='conditional',
               setpoint_weight_p=2.0)
    # e = 0.5: P = 4 (2 * 0.5) = 4, I would be 0.25; v > 1 and ki e > 0: I stays 0.
    assert ctrl.update(0.5, 0.0) == 1.0 and ctrl.integral == 0.0
    # r = 1, y = 1.25: e = -0.25, P = 4 (2 - 1.25) = 3, v > 1 but ki e < 0:
    # I = 0.5 * -0.25 = -0.125.
    assert ctrl.update(1.0, 1.25) == 1.0 and ctrl.integral == -0.125
    # r = y = 2: e = 0, P = 4 (4 - 2) = 8: clamped, and I does not move.
    assert ctrl.update(2.0, 2.0) == 1.0 and ctrl.integral == -0.125


def test_a_bumpless_retune_shifts_the_integrator_by_the_derivative_too():
    ctrl = PID(kp=1.0, kd=1.0, sample_time=0.5)
    ctrl.update(0.0, 0.0)
    # P = 1, df = 1 / 0.5 = 2, D = 2: u = 3.
    assert ctrl.update(0.0, -1.0) == 3.0
    # kd 1 -> 0.5: D 2 -> 1, so I = (1 + 2) - (1 + 1) = 1 keeps P + I + D = 3.
    ctrl.retune(kd=0.5)
    assert ctrl.integral == 1.0


# --- lead-lag, transfer function: the error is setpoint - measurement ----------------------


def test_the_error_is_setpoint_minus_measurement():
    # tau1 = tau2: the lead-lag is the gain; e = 1 - 0.25.
    assert LeadLag(gain=2.0, lead_time_constant=1.0).update(1.0, 0.25) == 1.5
    tf = TransferFunction(numerator=[4.0], denominator=[2.0])
    assert tf.update(1.0, 0.25) == 1.5


def test_a_static_gain_has_a0_one_and_leading_zeros_are_dropped():
    assert [list(c) for c in discretize([0.0, 3.0], [2.0], 0.1, 'tustin')] == [[1.5], [1.0]]
    assert [list(c) for c in discretize([0.0], [2.0], 0.1, 'zoh')] == [[0.0], [1.0]]


# --- transfer function: the refused forms --------------------------------------------------


@pytest.mark.parametrize('args, name, value, allowed', [
    (([1.0], [1.0], 0.1, 'foh'), 'discretization', 'foh',
     'one of tustin, zoh, backward_euler, discrete'),
    (((), [1.0], 0.1, 'zoh'), 'numerator', [], 'a non-empty list of finite numbers'),
    (([1.0], [0.0, 0.0], 0.1, 'zoh'), 'denominator', [0.0, 0.0],
     'a non-empty list of finite numbers, not all zero'),
    (([1.0], [0.0, 1.0], 0.1, 'discrete'), 'denominator', [0.0, 1.0],
     'a first coefficient a0 (of z^0) that is not zero: with a0 = 0 the controller would '
     'need future errors'),
    (([1.0, 0.0, 1.0], [1.0, 1.0], 0.1, 'tustin'), 'numerator', [1.0, 0.0, 1.0],
     'a polynomial in s of degree <= 1, the degree of the denominator (the transfer '
     'function must be proper)'),
])
def test_a_form_that_cannot_be_run_is_refused_with_the_reason(args, name, value, allowed):
    assert _refused(discretize, *args) == _message(name, value, allowed)


# --- transfer function: the histories across retunes ---------------------------------------


def _discrete(b, a):
    """Return a discrete transfer function ``b / a`` in powers of z^-1."""
    return TransferFunction(numerator=b, denominator=a, discretization='discrete')


def test_a_higher_order_after_a_retune_repeats_the_oldest_kept_error():
    ctrl = _discrete([1.0, 1.0], [1.0])
    assert [ctrl.update(e, 0.0) for e in (2.0, 3.0)] == [2.0, 5.0]     # e[n] + e[n-1]
    ctrl.retune(numerator=[1.0, 1.0, 1.0, 1.0])
    # Past errors 3 (kept), then 3, 3 (the oldest kept, repeated): 1 + 9.
    assert ctrl.update(1.0, 0.0) == 10.0


def test_an_order_cut_and_raised_again_keeps_only_the_newest():
    ctrl = _discrete([1.0, 1.0, 1.0, 1.0], [1.0])
    assert [ctrl.update(e, 0.0) for e in (1.0, 2.0, 3.0)] == [1.0, 3.0, 6.0]
    ctrl.retune(numerator=[1.0, 1.0])        # keeps 3
    ctrl.retune(numerator=[1.0, 1.0, 1.0, 1.0])
    assert ctrl.update(0.0, 0.0) == 9.0      # 3 + 3 + 3


def test_a_raised_order_shifts_the_repeated_error_out():
    ctrl = _discrete([1.0, 1.0], [1.0])
    ctrl.update(5.0, 0.0)
    ctrl.retune(numerator=[1.0, 1.0, 1.0])   # past errors 5, 5
    assert [ctrl.update(e, 0.0) for e in (1.0, 2.0)] == [11.0, 8.0]   # 1 + 5 + 5, 2 + 1 + 5
    ctrl.retune(numerator=[1.0, 1.0, 1.0, 1.0])
    # Past errors 2, 1, then 1 repeated: 0 + 2 + 1 + 1.
    assert ctrl.update(0.0, 0.0) == 4.0


def test_past_outputs_follow_the_same_rules():
    ctrl = _discrete([1.0], [1.0, -0.5])
    assert [ctrl.update(e, 0.0) for e in (2.0, 0.0)] == [2.0, 1.0]     # u = e + u[n-1] / 2
    ctrl.retune(denominator=[1.0, 0.0, 0.0, -0.5])
    # Past outputs 1, 1, 1: u = 0 + 0.5 * u[n-3] = 0.5.
    assert ctrl.update(0.0, 0.0) == 0.5
    cut = _discrete([1.0], [1.0, 0.0, 0.0, 0.0])
    assert [cut.update(e, 0.0) for e in (1.0, 2.0, 3.0)] == [1.0, 2.0, 3.0]
    cut.retune(denominator=[1.0, 0.0])       # keeps 3
    cut.retune(denominator=[1.0, -1.0, -1.0, -1.0])
    assert cut.update(0.0, 0.0) == 9.0       # 3 + 3 + 3
