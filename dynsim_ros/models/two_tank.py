"""
Two liquid tanks in series, non-interacting or interacting (Klee & Allen 1.1, 2.9).

Tank 1 (area ``A1``, level ``H1``) takes the inflow ``F1`` and feeds tank 2
(area ``A2``, level ``H2``), which also takes ``F2`` and drains through
``R2``: ``A1 dH1/dt = F1 - F12`` and ``A2 dH2/dt = F12 + F2 - H2/R2``.

- ``non_interacting``: tank 1 drains into the top of tank 2, ``F12 = H1/R12``.
- ``interacting``: the tanks are joined at the bottom, ``F12 = (H1 - H2)/R12``;
  the flow reverses (tank 2 to tank 1) when ``H2 > H1``.

Levels never go below zero and an empty tank has nothing to give: every
flow is computed from the levels clipped at zero.  With inflows >= 0 (the
input ranges) the exact solution never reaches negative levels, so both
couplings are linear where the model lives and declare ``linear = True``
(``A, B, C, D`` as in section 2.6); the clipping only catches numerical
overshoot of a coarse step.  The default parameters are the book-like
example 2.9 values of ``config/two_tank_example_2_9.yaml`` in SI.
"""

from dynsim_ros.models.base import input_limit, Model
from dynsim_ros.models.tank import MAX_INFLOW
from dynsim_ros.params.spec import Param
import numpy as np

#: 1 ft^2 in m^2 and 1 ft per ft^3/min in s/m^2 (spec section 10).
_FT2 = 0.09290304
_FT_PER_CFM = 0.3048 * 60.0 / 0.028316846592


def _positive(name, default, description, unit):
    """Return the spec of a parameter that must be > 0."""
    return Param(name, default, description, unit=unit, minimum=0.0, min_exclusive=True)


class TwoTank(Model):
    """Two tanks; states ``level1``, ``level2`` [m], inputs ``inflow1``, ``inflow2`` [m^3/s]."""

    name = 'two_tank'
    parameters = (
        _positive('area1', 10.0 * _FT2, 'cross-sectional area of tank 1', 'm^2'),
        _positive('area2', 5.0 * _FT2, 'cross-sectional area of tank 2', 'm^2'),
        _positive('resistance12', 1.0 * _FT_PER_CFM,
                  'resistance R12 of the flow from tank 1 to tank 2', 's/m^2'),
        _positive('resistance2', 2.0 * _FT_PER_CFM,
                  'resistance R2 of the outflow of tank 2 (F0 = H2/R2)', 's/m^2'),
        Param('coupling', 'interacting',
              'non_interacting: F12 = H1/R12; interacting: F12 = (H1 - H2)/R12',
              kind='str', choices=('non_interacting', 'interacting')),
        Param('initial_level1', 0.0, 'level of tank 1 at start and after reset', unit='m',
              minimum=0.0),
        Param('initial_level2', 0.0, 'level of tank 2 at start and after reset', unit='m',
              minimum=0.0),
        input_limit('inflow1', MAX_INFLOW, 'm^3/s', 'inflow'),
        input_limit('inflow2', MAX_INFLOW, 'm^3/s', 'inflow'),
    )
    linear = True
    state_names = ('level1', 'level2')
    input_names = ('inflow1', 'inflow2')
    output_names = ('flow12', 'outflow', 'volume')
    units = {'level1': 'm', 'level2': 'm', 'inflow1': 'm^3/s', 'inflow2': 'm^3/s',
             'flow12': 'm^3/s', 'outflow': 'm^3/s', 'volume': 'm^3'}

    def configure(self):
        """Note whether the tanks interact; each inflow is in ``[0, max_inflow<i>]``."""
        self._interacting = self.params['coupling'] == 'interacting'
        self.input_ranges = {n: (0.0, self.params[f'max_{n}']) for n in self.input_names}

    def _flows(self, x):
        """Return ``(F12, F0)`` [m^3/s] from the levels clipped at zero."""
        h1, h2 = max(float(x[0]), 0.0), max(float(x[1]), 0.0)
        p = self.params
        f12 = (h1 - h2 if self._interacting else h1) / p['resistance12']
        return f12, h2 / p['resistance2']

    def f(self, t, x, u):
        """Return ``(dH1/dt, dH2/dt)``."""
        f12, f0 = self._flows(x)
        p = self.params
        return np.array([(float(u[0]) - f12) / p['area1'],
                         (f12 + float(u[1]) - f0) / p['area2']])

    def g(self, t, x, u):
        """Return the flow from tank 1 to 2, the outflow and the total volume."""
        f12, f0 = self._flows(x)
        p = self.params
        volume = p['area1'] * max(float(x[0]), 0.0) + p['area2'] * max(float(x[1]), 0.0)
        return np.array([f12, f0, volume])

    def initial_state(self):
        """Return the initial levels."""
        return np.array([self.params['initial_level1'], self.params['initial_level2']])

    def constrain(self, x):
        """Clip both levels at zero."""
        return np.maximum(x, 0.0)

    def matrices(self):
        """Return ``(A, B, C, D)``, valid while both levels are >= 0."""
        p = self.params
        a1, a2 = p['area1'], p['area2']
        g12, g2 = 1.0 / p['resistance12'], 1.0 / p['resistance2']
        back = g12 if self._interacting else 0.0
        a = np.array([[-g12 / a1, back / a1],
                      [g12 / a2, -(back + g2) / a2]])
        b = np.diag([1.0 / a1, 1.0 / a2])
        c = np.array([[g12, -back], [0.0, g2], [a1, a2]])
        return a, b, c, np.zeros((3, 2))

    def health(self, x):
        """Report empty tanks and reversed flow (tank 2 to tank 1)."""
        notes = [f'tank {i + 1} empty' for i in range(2) if x[i] <= 0.0]
        if self._interacting and x[1] > x[0]:
            notes.append('flow reversed (tank 2 to tank 1)')
        return notes
