"""
Table suspension: a mass on springs and dampers (Klee & Allen example 2.2).

``m x'' + c x' + k x = f + d``, with ``x`` measured from the static
equilibrium, ``f`` the applied force and ``d`` a disturbance force (the two
inputs are summed).  Natural frequency ``wn = sqrt(k/m)``, damping ratio
``zeta = c / (2 sqrt(k m))``, static gain ``1/k``.  The defaults are the
book's values in SI with the book's rounding (m = 40 lbm = 40/32.2 slug,
k = 45 lbf/ft, c = 4 lbf s/ft): see ``config/table_example_2_2.yaml``.
"""

from dynsim_ros.models.base import input_limit, Model
from dynsim_ros.params.spec import Param
import numpy as np


#: Default largest absolute force [N] of each input: about a tonne-force.
MAX_FORCE = 1.0e4


class Table(Model):
    """Mass-spring-damper; states ``position`` [m], ``velocity`` [m/s]."""

    name = 'table'
    parameters = (
        Param('mass', 18.12907, 'mass of the table and its load', unit='kg',
              minimum=0.0, min_exclusive=True),
        Param('stiffness', 656.7256, 'total spring stiffness k', unit='N/m', minimum=0.0),
        Param('damping', 58.37561, 'total damping coefficient c', unit='N s/m', minimum=0.0),
        Param('initial_position', 0.0, 'displacement from equilibrium at start', unit='m'),
        Param('initial_velocity', 0.0, 'velocity at start', unit='m/s'),
        input_limit('force', MAX_FORCE, 'N', 'absolute force'),
        input_limit('disturbance', MAX_FORCE, 'N', 'absolute force'),
    )
    linear = True
    state_names = ('position', 'velocity')
    input_names = ('force', 'disturbance')
    output_names = ('acceleration',)
    units = {'position': 'm', 'velocity': 'm/s', 'force': 'N', 'disturbance': 'N',
             'acceleration': 'm/s^2'}

    def configure(self):
        """Each input is in ``[-max_<input>, max_<input>]``."""
        self.input_ranges = {n: (-self.params[f'max_{n}'], self.params[f'max_{n}'])
                             for n in self.input_names}

    def matrices(self):
        """Return ``(A, B, C, D)``; the output is the acceleration."""
        p = self.params
        m, k, c = p['mass'], p['stiffness'], p['damping']
        a = np.array([[0.0, 1.0], [-k / m, -c / m]])
        b = np.array([[0.0, 0.0], [1.0 / m, 1.0 / m]])
        return a, b, a[1:].copy(), b[1:].copy()

    def _acceleration(self, x, u):
        """Return ``x''`` [m/s^2] for state ``x`` and inputs ``u``."""
        p = self.params
        force = float(u[0]) + float(u[1])
        return (force - p['damping'] * float(x[1]) - p['stiffness'] * float(x[0])) / p['mass']

    def f(self, t, x, u):
        """Return ``(x', x'')``."""
        return np.array([float(x[1]), self._acceleration(x, u)])

    def g(self, t, x, u):
        """Return the acceleration."""
        return np.array([self._acceleration(x, u)])

    def initial_state(self):
        """Return the initial position and velocity."""
        return np.array([self.params['initial_position'], self.params['initial_velocity']])
