"""
A discrete two-degree-of-freedom PID controller with anti-windup.

With setpoint r, measurement y, error e = r - y and sample time T, the
command at sample n is ``u = sat(P + I + D)`` where

* ``P = kp (b r - y)`` (``b`` = ``setpoint_weight_p``);
* ``I`` integrates ``ki e`` by **backward Euler**, ``I[n] = I[n-1] + ki T e[n]``,
  so the integral acts already on the sample where the error appears;
* ``D = kd df`` where ``df`` is the derivative of ``w = c r - y``
  (``c`` = ``setpoint_weight_d``; the default c = 0 differentiates the
  measurement only, so a setpoint step gives no derivative kick) through the
  first-order filter ``Tf df' + df = w'`` (``Tf`` =
  ``derivative_time_constant``), discretised by the **backward difference**
  ``df[n] = (Tf df[n-1] + w[n] - w[n-1]) / (Tf + T)``.  It is stable and free
  of ringing for every ``Tf >= 0``; ``Tf = 0`` is the plain backward
  difference ``(w[n] - w[n-1]) / T``.

Anti-windup (``anti_windup``), active only while the command is clamped and
``ki`` is non-zero:

* ``back_calculation`` (default): the integrator is pulled towards the
  limit, ``I' = ki e + (u - v) / Tt`` with v = P + I + D the unclamped and
  u the clamped command and tracking time constant ``Tt`` =
  ``tracking_time_constant``; the tracking term is taken implicitly
  (backward Euler as well), ``I[n] (1 + T/Tt) = I[n-1] + ki T e + (T/Tt)
  (u_lim - P - D)``, which is stable for every ``Tt``.  ``Tt = 0`` (the
  default) is its limit: the integrator is set so that ``P + I + D`` equals
  the limit, so the command leaves the limit as soon as the error allows.
* ``conditional``: the integrator stands still while the command is clamped
  and the integral would push it further into the limit.
* ``none``: no protection (the integrator winds up), for comparison.

Gain changes at run time (:meth:`PID.retune`) are bumpless: the integrator
absorbs the change of the proportional and derivative terms at the last
sample, so ``P + I + D`` does not jump.  With ``ki = 0`` the integrator then
acts as a constant bias (a manual reset), which is the usual behaviour of a
P or PD controller after a bumpless transfer.
"""

from dynsim_ros.control.base import COMMON_PARAMETERS, Controller
from dynsim_ros.params.spec import Param

ANTI_WINDUP = ('back_calculation', 'conditional', 'none')


class PID(Controller):
    """Discrete 2-DOF PID controller; see the module docstring for the formulas."""

    name = 'pid'
    parameters = COMMON_PARAMETERS + (
        Param('kp', 1.0, 'Proportional gain'),
        Param('ki', 0.0, 'Integral gain', unit='1/s'),
        Param('kd', 0.0, 'Derivative gain', unit='s'),
        Param('derivative_time_constant', 0.0,
              'Time constant of the derivative filter (0 = unfiltered)', unit='s',
              minimum=0.0),
        Param('setpoint_weight_p', 1.0,
              'Setpoint weight b of the proportional term (P acts on b r - y)', minimum=0.0),
        Param('setpoint_weight_d', 0.0,
              'Setpoint weight c of the derivative term (D acts on c r - y; 0 = on y only)',
              minimum=0.0),
        Param('anti_windup', 'back_calculation', 'Integrator anti-windup method', kind='str',
              choices=ANTI_WINDUP),
        Param('tracking_time_constant', 0.0,
              'Back-calculation tracking time constant (0 = hold P+I+D at the limit)',
              unit='s', minimum=0.0),
    )

    def reset(self):
        """Clear the integrator and the derivative filter."""
        super().reset()
        self.integral = 0.0
        self._df = 0.0
        self._last = None  # (r, y) of the last sample
        self._v = 0.0  # unsaturated P + I + D of the last sample

    def _terms(self, params, r, y):
        """Return ``(P, w)``: the proportional term and the derivative's input."""
        p = params['kp'] * (params['setpoint_weight_p'] * r - y)
        return p, params['setpoint_weight_d'] * r - y

    def _step(self, r, y):
        """Compute one sample's command and advance the integrator and filter."""
        par = self.params
        t = par['sample_time']
        e = r - y
        p, w = self._terms(par, r, y)
        w_prev = w if self._last is None else self._terms(par, *self._last)[1]
        tf = par['derivative_time_constant']
        self._df = (tf * self._df + (w - w_prev)) / (tf + t)
        d = par['kd'] * self._df
        ki = par['ki']
        integral = self.integral + ki * t * e
        v = p + integral + d
        low, high = par['output_min'], par['output_max']
        saturated = v > high or v < low
        if saturated and ki != 0.0:
            limit = high if v > high else low
            method = par['anti_windup']
            if method == 'back_calculation':
                tt = par['tracking_time_constant']
                if tt == 0.0:
                    integral = limit - p - d
                else:
                    k = t / tt
                    integral = (integral + k * (limit - p - d)) / (1.0 + k)
            elif method == 'conditional' and (ki * e > 0.0) == (v > high):
                integral = self.integral
            v = p + integral + d
        self.integral = integral
        self._v = v
        self._last = (r, y)
        command = self.clamp(v)
        self.saturated = saturated
        return command

    def _retuned(self, old_params, old_design):
        """Shift the integrator so that P + I + D at the last sample is unchanged."""
        if self._last is None:
            return
        p_old, _ = self._terms(old_params, *self._last)
        p_new, _ = self._terms(self.params, *self._last)
        d_old = old_params['kd'] * self._df
        d_new = self.params['kd'] * self._df
        self.integral += (p_old + d_old) - (p_new + d_new)
