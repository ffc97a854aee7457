"""
A liquid tank with linear or square-root outflow (Klee & Allen 1.2-1.3).

``A dH/dt = F1 - F0`` with ``F0 = H / R`` (linear) or ``F0 = c sqrt(H)``.
The level never goes below zero and an empty tank has no outflow.  With a
rim (``max_level > 0``) the level stops there and the excess inflow leaves
as the ``spill`` output.
"""

import math

from dynsim_ros.models.base import input_limit, Model
from dynsim_ros.params.spec import Param, ParameterError
import numpy as np


#: Default largest inflow [m^3/s] of the tanks' valves: a large industrial valve.
MAX_INFLOW = 10.0


class Tank(Model):
    """Single tank; state ``level`` [m], input ``inflow`` [m^3/s] in ``[0, max_inflow]``."""

    name = 'tank'
    parameters = (
        Param('area', 0.9290304, 'cross-sectional area of the tank', unit='m^2',
              minimum=0.0, min_exclusive=True),
        Param('resistance', 1291.669, 'outflow resistance R of the linear model (F0 = H/R)',
              unit='s/m^2', minimum=0.0, min_exclusive=True),
        Param('outflow_model', 'linear', 'outflow law: linear (H/R) or sqrt (c sqrt(H))',
              kind='str', choices=('linear', 'sqrt')),
        Param('discharge_coefficient', 8.5484e-4,
              'coefficient c of the square-root outflow F0 = c sqrt(H)', unit='m^2.5/s',
              minimum=0.0, min_exclusive=True),
        Param('max_level', 0.0, 'rim height; the excess spills over it (0 = no rim)',
              unit='m', minimum=0.0),
        Param('initial_level', 1.2192, 'level at start and after reset', unit='m',
              minimum=0.0),
        input_limit('inflow', MAX_INFLOW, 'm^3/s', 'inflow'),
    )
    state_names = ('level',)
    input_names = ('inflow',)
    output_names = ('level', 'outflow', 'spill')
    units = {'level': 'm', 'inflow': 'm^3/s', 'outflow': 'm^3/s', 'spill': 'm^3/s'}

    def configure(self):
        """Check that the initial level is within the rim; the inflow is in [0, max_inflow]."""
        p = self.params
        self.input_ranges = {'inflow': (0.0, p['max_inflow'])}
        if p['max_level'] > 0.0 and p['initial_level'] > p['max_level']:
            raise ParameterError('initial_level', p['initial_level'],
                                 f"a level <= max_level ({p['max_level']:g}) [m]")
        self.linear = p['outflow_model'] == 'linear' and p['max_level'] == 0.0

    def _outflow(self, level):
        """Return the outflow [m^3/s] at ``level``; zero when empty."""
        level = max(float(level), 0.0)
        if self.params['outflow_model'] == 'linear':
            return level / self.params['resistance']
        return self.params['discharge_coefficient'] * math.sqrt(level)

    def _at_rim(self, level):
        """Return whether the level has reached the rim."""
        rim = self.params['max_level']
        return rim > 0.0 and level >= rim

    def f(self, t, x, u):
        """Return ``dH/dt``; zero at the rim while the net inflow is positive."""
        net = float(u[0]) - self._outflow(x[0])
        if self._at_rim(x[0]) and net > 0.0:
            net = 0.0
        return np.array([net / self.params['area']])

    def g(self, t, x, u):
        """Return level, outflow and spill."""
        outflow = self._outflow(x[0])
        spill = max(float(u[0]) - outflow, 0.0) if self._at_rim(x[0]) else 0.0
        return np.array([max(float(x[0]), 0.0), outflow, spill])

    def initial_state(self):
        """Return the initial level."""
        return np.array([self.params['initial_level']])

    def constrain(self, x):
        """Clip the level to ``[0, max_level]`` (no upper bound without a rim)."""
        rim = self.params['max_level']
        return np.clip(x, 0.0, rim if rim > 0.0 else np.inf)

    def matrices(self):
        """Return ``(A, B, C, D)`` of the linear-outflow tank without a rim."""
        if not self.linear:
            return super().matrices()
        area, res = self.params['area'], self.params['resistance']
        a = np.array([[-1.0 / (area * res)]])
        b = np.array([[1.0 / area]])
        c = np.array([[1.0], [1.0 / res], [0.0]])
        d = np.zeros((3, 1))
        return a, b, c, d

    def linearize(self, x=None, u=None, t=0.0):
        """
        Return the analytic ``(A, B)`` of the open tank about ``(x, u)``.

        The empty-tank clip and the rim only stop the level, so they are left
        out (a central difference across them would halve the slope).  The
        square-root law has an infinite slope at an empty tank; there it is
        linearised about the level ``(F/c)^2`` the inflow settles at, and is
        neutral (``A = 0``) with no inflow.  Defaults: the initial level and
        zero inflow.
        """
        p = self.params
        level = p['initial_level'] if x is None else max(float(np.ravel(x)[0]), 0.0)
        inflow = 0.0 if u is None else max(float(np.ravel(u)[0]), 0.0)
        if p['outflow_model'] == 'linear':
            slope = 1.0 / p['resistance']
        else:
            coeff = p['discharge_coefficient']
            level = level if level > 0.0 else (inflow / coeff) ** 2
            slope = coeff / (2.0 * math.sqrt(level)) if level > 0.0 else 0.0
        return np.array([[-slope / p['area']]]), np.array([[1.0 / p['area']]])

    def health(self, x):
        """Report an empty tank or one at its rim."""
        notes = []
        if x[0] <= 0.0:
            notes.append('tank empty')
        if self._at_rim(x[0]):
            notes.append('tank at rim (spilling)')
        return notes
