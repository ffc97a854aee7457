"""
The lead-lag controller of the book's feedback loop (Klee & Allen, section 2.5).

``tau2 u' + u = Kc (tau1 e' + e)`` with e = setpoint - measurement, that is
``U/E = Kc (tau1 s + 1) / (tau2 s + 1)``.  It is split into a direct term and
a first-order lag ``v`` of the error::

    u = Kc (r e + (1 - r) v),   tau2 v' + v = e,   r = tau1 / tau2

so tau1 > tau2 is a lead, tau1 < tau2 a lag and tau1 = 0 a pure first-order
lag.  The lag is discretised at sample time T by ``discretization``:

* ``zoh`` (default): exact for an error held constant over each sample,
  ``v[n+1] = a v[n] + (1 - a) e[n]`` with ``a = exp(-T / tau2)``;
* ``tustin``: the bilinear transform ``s = (2/T) (z - 1)/(z + 1)``,
  ``v[n] = a v[n-1] + g (e[n] + e[n-1])`` with ``a = (2 tau2 - T)/(2 tau2 + T)``,
  ``g = T/(2 tau2 + T)``.

Both are the discretisations of the whole transfer function by the same
method (the split into partial fractions commutes with them).  The state
``v`` is a lagged error, so a retune keeps it as it is.  The command is
clamped to ``[output_min, output_max]`` (a lead-lag has no integrator, so
clamping alone does not wind up).
"""

import math

from dynsim_ros.control.base import COMMON_PARAMETERS, Controller
from dynsim_ros.params.spec import Param


class LeadLag(Controller):
    """Discrete lead-lag compensator ``Kc (tau1 s + 1) / (tau2 s + 1)``."""

    name = 'lead_lag'
    parameters = COMMON_PARAMETERS + (
        Param('gain', 1.0, 'Controller gain Kc'),
        Param('lead_time_constant', 0.0, 'Lead time constant tau1', unit='s', minimum=0.0),
        Param('lag_time_constant', 1.0, 'Lag time constant tau2', unit='s', minimum=0.0,
              min_exclusive=True),
        Param('discretization', 'zoh', 'Discretisation of the lag', kind='str',
              choices=('zoh', 'tustin')),
    )

    @classmethod
    def design(cls, params):
        """Return ``(a, g)``: the lag's pole and input coefficient."""
        t, tau2 = params['sample_time'], params['lag_time_constant']
        if params['discretization'] == 'zoh':
            a = math.exp(-t / tau2)
            return a, 1.0 - a
        return (2.0 * tau2 - t) / (2.0 * tau2 + t), t / (2.0 * tau2 + t)

    def reset(self):
        """Set the lag's state and the previous error to zero."""
        super().reset()
        self._v = 0.0
        self._e_prev = 0.0

    def _step(self, setpoint, measurement):
        """Compute one sample's command and advance the lag."""
        par = self.params
        a, g = self._design
        e = setpoint - measurement
        ratio = par['lead_time_constant'] / par['lag_time_constant']
        if par['discretization'] == 'tustin':
            self._v = a * self._v + g * (e + self._e_prev)
            v = self._v
        else:
            v = self._v
            self._v = a * v + g * e
        self._e_prev = e
        return self.clamp(par['gain'] * (ratio * e + (1.0 - ratio) * v))
