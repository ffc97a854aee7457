"""
A linear time-invariant plant ``x' = A x + B u``, ``y = C x + D u`` (section 2.6).

The matrices are flat row-major lists (ROS 2 array parameters cannot be
nested); their shapes follow from the name lists: with ``n`` states, ``m``
inputs and ``p`` outputs, ``a`` has ``n*n`` numbers, ``b`` ``n*m``, ``c``
``p*n`` and ``d`` ``p*m``.  ``d`` and ``initial_state`` may be empty,
meaning zeros.  There must be at least one state, one input and one output.
The names become topic names: each is letters, digits and underscores, not
starting with a digit, and every name is used once across the three lists.
The names fix the dimensions and the topics, so a node takes them at start
only (read-only); the matrices may change at run time with the same shapes.

The default is a unit-gain first-order lag with a time constant of 1 s,
``x' = -x + u``, ``y = x`` (state ``x``, input ``u``, output ``y``), starting
at zero; ``d`` and ``initial_state`` default to empty (zeros) so that a new
set of names needs only ``a``, ``b`` and ``c``.

Each input ``i`` takes samples in ``[-max_inputs[i], max_inputs[i]]``
(empty: 1e6 for every input).
"""

import re

from dynsim_ros.models.base import Model
from dynsim_ros.params.spec import Param, ParameterError
import numpy as np

_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')

#: Default largest absolute sample of an LTI input (unitless).
MAX_INPUT = 1.0e6


class LTI(Model):
    """State-space plant with named states, inputs and outputs."""

    name = 'lti'
    parameters = (
        Param('a', (-1.0,), 'state matrix A, row-major, n*n numbers', kind='float_list',
              unit='1/s'),
        Param('b', (1.0,), 'input matrix B, row-major, n*m numbers', kind='float_list'),
        Param('c', (1.0,), 'output matrix C, row-major, p*n numbers', kind='float_list'),
        Param('d', (), 'feedthrough matrix D, row-major, p*m numbers (empty = zeros)',
              kind='float_list'),
        Param('state_names', ('x',), 'names of the n states', kind='str_list',
              read_only=True),
        Param('input_names', ('u',), 'names of the m inputs (input topics)', kind='str_list',
              read_only=True),
        Param('output_names', ('y',), 'names of the p outputs (output topics)',
              kind='str_list', read_only=True),
        Param('initial_state', (), 'state at start and after reset, n numbers '
              '(empty = zeros)', kind='float_list'),
        Param('max_inputs', (), 'largest absolute sample of each input, m numbers '
              f'(empty = {MAX_INPUT:g} each)', kind='float_list', minimum=0.0,
              min_exclusive=True),
    )
    linear = True

    def configure(self):
        """Check the names and shape the matrices; raise ParameterError on a mismatch."""
        p = self.params
        seen = {}
        for key in ('state_names', 'input_names', 'output_names'):
            names = p[key]
            if not names:
                raise ParameterError(key, list(names), 'a list of at least one name')
            for name in names:
                if not _NAME.match(name):
                    raise ParameterError(
                        key, list(names), f'names of letters, digits and underscores, not '
                        f'starting with a digit (bad name {name!r})')
                if name in seen:
                    raise ParameterError(
                        key, list(names), f'unique names; {name!r} is already used in '
                        f'{seen[name]}')
                seen[name] = key
        self.state_names = tuple(p['state_names'])
        self.input_names = tuple(p['input_names'])
        self.output_names = tuple(p['output_names'])
        n, m, q = len(self.state_names), len(self.input_names), len(self.output_names)
        self._a = self._shaped('a', n, n, 'states', 'states')
        self._b = self._shaped('b', n, m, 'states', 'inputs')
        self._c = self._shaped('c', q, n, 'outputs', 'states')
        self._d = self._shaped('d', q, m, 'outputs', 'inputs', empty_zeros=True)
        x0 = p['initial_state']
        if x0 and len(x0) != n:
            raise ParameterError(
                'initial_state', list(x0), f'a list of length {n} (one number per state), '
                f'got length {len(x0)}; or empty for zeros')
        self._x0 = np.array(x0, dtype=float) if x0 else np.zeros(n)
        limits = p['max_inputs']
        if limits and len(limits) != m:
            raise ParameterError(
                'max_inputs', list(limits), f'a list of length {m} (one number per input), '
                f'got length {len(limits)}; or empty for {MAX_INPUT:g} each')
        limits = limits or (MAX_INPUT,) * m
        self.input_ranges = {name: (-lim, lim) for name, lim in zip(self.input_names, limits)}

    def _shaped(self, key, rows, cols, row_what, col_what, empty_zeros=False):
        """Return parameter ``key`` as a ``rows x cols`` matrix, or raise."""
        values = self.params[key]
        if empty_zeros and not values:
            return np.zeros((rows, cols))
        if len(values) != rows * cols:
            raise ParameterError(
                key, list(values),
                f'a list of length {rows * cols} ({row_what} x {col_what} = {rows} x {cols}, '
                f'row-major), got length {len(values)}'
                + ('; or empty for zeros' if empty_zeros else ''))
        return np.array(values, dtype=float).reshape(rows, cols)

    def f(self, t, x, u):
        """Return ``A x + B u``."""
        return self._a @ np.asarray(x, dtype=float) + self._b @ np.asarray(u, dtype=float)

    def g(self, t, x, u):
        """Return ``C x + D u``."""
        return self._c @ np.asarray(x, dtype=float) + self._d @ np.asarray(u, dtype=float)

    def initial_state(self):
        """Return the initial state."""
        return self._x0.copy()

    def matrices(self):
        """Return copies of ``(A, B, C, D)``."""
        return self._a.copy(), self._b.copy(), self._c.copy(), self._d.copy()
