"""
Aircraft pitch dynamics behind an elevator actuator (Klee & Allen example 2.8).

The airframe is a linear model ``z' = A z + B delta`` in the states angle of
attack ``alpha`` [rad], pitch rate ``q`` [rad/s] and pitch angle ``theta``
[rad].  The default ``A`` and ``B`` are the public linearised longitudinal
model of a commercial jet of the University of Michigan "Control Tutorials
for MATLAB and Simulink" (spec section 7), whose transfer function is
``theta/delta = (1.151 s + 0.1774) / (s^3 + 0.739 s^2 + 0.921 s)``.

The elevator actuator between the controller and the airframe is a
first-order lag of the command clipped to the deflection limit:
``tau delta' = clip(delta_cmd, -limit, limit) - delta``.  The default
``tau = 0.05 s`` (a 20 rad/s corner) is the usual size of a hydraulic
elevator servo (the classic F-16 model uses ``20.2/(s + 20.2)``): an order
of magnitude faster than the pitch loop, which must rise within about 2 s,
so it changes the airframe's design little, yet it is resolved by the step
sizes of a real-time loop (explicit Euler is stable for steps below
``2 tau = 0.1 s``).  The default limit 0.35 rad is about 20 degrees.

With a limit the model is nonlinear (``linear = False``: no ``zoh``; the
numerical linearisation about an unsaturated point gives the small-signal
matrices).  ``elevator_limit = 0`` means no limit; then the model is linear
and :meth:`AircraftPitch.matrices` gives ``A, B, C, D``.

A command beyond ``max_elevator_cmd`` (default pi/2 rad, 90 degrees) is not
a command at all: the plant node refuses it; one within it but beyond the
deflection limit is clipped by the actuator.
"""

import math

from dynsim_ros.models.base import input_limit, Model
from dynsim_ros.params.spec import Param, ParameterError
import numpy as np

_AIRFRAME_A = (-0.313, 56.7, 0.0,
               -0.0139, -0.426, 0.0,
               0.0, 56.7, 0.0)
_AIRFRAME_B = (0.232, 0.0203, 0.0)


class AircraftPitch(Model):
    """Pitch plant; states alpha, pitch_rate, pitch, elevator; input ``elevator_cmd`` [rad]."""

    name = 'aircraft_pitch'
    parameters = (
        Param('airframe_a', _AIRFRAME_A,
              'airframe matrix A, 9 numbers, row-major 3x3 for (alpha, pitch_rate, pitch)',
              kind='float_list', unit='1/s'),
        Param('airframe_b', _AIRFRAME_B,
              'airframe input matrix B, 3 numbers: effect of the elevator on '
              '(alpha, pitch_rate, pitch)', kind='float_list', unit='1/s'),
        Param('actuator_time_constant', 0.05, 'time constant of the elevator actuator lag',
              unit='s', minimum=0.0, min_exclusive=True),
        Param('elevator_limit', 0.35,
              'largest elevator deflection either way (0 = no limit)', unit='rad',
              minimum=0.0, maximum=math.pi / 2),
        Param('initial_alpha', 0.0, 'angle of attack at start', unit='rad'),
        Param('initial_pitch_rate', 0.0, 'pitch rate at start', unit='rad/s'),
        Param('initial_pitch', 0.0, 'pitch angle at start', unit='rad'),
        input_limit('elevator_cmd', math.pi / 2, 'rad', 'absolute elevator command'),
    )
    state_names = ('alpha', 'pitch_rate', 'pitch', 'elevator')
    input_names = ('elevator_cmd',)
    #: ``flight_path_angle`` is ``pitch - alpha`` (small perturbations).
    output_names = ('pitch', 'pitch_rate', 'elevator', 'flight_path_angle')
    units = {'alpha': 'rad', 'pitch_rate': 'rad/s', 'pitch': 'rad', 'elevator': 'rad',
             'elevator_cmd': 'rad', 'flight_path_angle': 'rad'}

    def configure(self):
        """Shape the airframe matrices; the model is linear without a limit."""
        p = self.params
        for name, size in (('airframe_a', 9), ('airframe_b', 3)):
            if len(p[name]) != size:
                raise ParameterError(
                    name, list(p[name]),
                    f'a list of exactly {size} numbers (got {len(p[name])})')
        self._a = np.array(p['airframe_a'], dtype=float).reshape(3, 3)
        self._b = np.array(p['airframe_b'], dtype=float)
        self._limit = p['elevator_limit']
        self.linear = self._limit == 0.0
        self.input_ranges = {'elevator_cmd': (-p['max_elevator_cmd'], p['max_elevator_cmd'])}

    def _command(self, u):
        """Return the elevator command clipped to the deflection limit [rad]."""
        cmd = float(u[0])
        return min(max(cmd, -self._limit), self._limit) if self._limit > 0.0 else cmd

    def f(self, t, x, u):
        """Return the airframe derivatives and the actuator's ``delta'``."""
        x = np.asarray(x, dtype=float)
        derivative = np.empty(4)
        derivative[:3] = self._a @ x[:3] + self._b * x[3]
        derivative[3] = (self._command(u) - x[3]) / self.params['actuator_time_constant']
        return derivative

    def g(self, t, x, u):
        """Return pitch, pitch rate, elevator deflection and flight path angle."""
        return np.array([x[2], x[1], x[3], x[2] - x[0]], dtype=float)

    def initial_state(self):
        """Return the initial airframe state with the elevator at zero."""
        p = self.params
        return np.array([p['initial_alpha'], p['initial_pitch_rate'], p['initial_pitch'], 0.0])

    def constrain(self, x):
        """Keep the elevator within its limit (against numerical overshoot)."""
        if self._limit > 0.0:
            x = np.array(x, dtype=float)
            x[3] = min(max(x[3], -self._limit), self._limit)
        return x

    def matrices(self):
        """Return ``(A, B, C, D)`` of the unlimited model (``elevator_limit = 0``)."""
        if not self.linear:
            raise TypeError("model 'aircraft_pitch' is nonlinear while elevator_limit > 0 "
                            '(set elevator_limit to 0 for the linear model)')
        inv_tau = 1.0 / self.params['actuator_time_constant']
        a = np.zeros((4, 4))
        a[:3, :3] = self._a
        a[:3, 3] = self._b
        a[3, 3] = -inv_tau
        b = np.array([[0.0], [0.0], [0.0], [inv_tau]])
        c = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0], [-1.0, 0.0, 1.0, 0.0]])
        return a, b, c, np.zeros((4, 1))

    def health(self, x):
        """Report an elevator at its deflection limit."""
        if self._limit > 0.0 and abs(x[3]) >= 0.999 * self._limit:
            return ['elevator at its limit']
        return []
