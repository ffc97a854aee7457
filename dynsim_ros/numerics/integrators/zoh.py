"""
Exact discretisation of a linear model for an input held over each frame.

For ``x' = A x + B u`` with ``u`` constant over the frame the exact update
is ``x(n+1) = Phi x(n) + Gamma u(n)``, ``Phi = expm(A T)`` and
``Gamma = int_0^T expm(A s) ds B`` (Klee & Allen 2.6).  Both come from one
matrix exponential of the augmented matrix ``[[A, B], [0, 0]] T``, whose
exponential is ``[[Phi, Gamma], [0, I]]``.

The method is exact whatever the step size when the input really is held
(a sampled-data plant): its ``order`` is ``math.inf``.  With an input that
varies within the frame its error is that of holding the frame-start
sample, first order.  It samples its input at the frame start only (stage
time 0) and is real-time compatible.  ``scipy.linalg`` is imported on first
use only, so importing the integrator registry stays fast.  It is stable whenever the plant is:
the amplification factors are ``exp(lambda T)``.
"""

import math

from dynsim_ros.numerics.integrators.base import Integrator, IntegratorError
import numpy as np


class ZeroOrderHold(Integrator):
    """Exact update of a linear model under a zero-order-held input."""

    name = 'zoh'
    #: Exact for held inputs at any step size.
    order = math.inf
    stage_times = (0.0,)
    #: The update ``Phi x + Gamma u`` evaluates no derivative.
    evaluations = 0

    def reset(self):
        """Drop the cached ``Phi`` and ``Gamma``."""
        self._cache = None

    def check(self, model):
        """Refuse a nonlinear model; the message suggests other methods."""
        super().check(model)
        if not model.linear:
            raise IntegratorError(
                f"integrator 'zoh' (exact discretisation for a held input) needs a linear "
                f"model, but model '{model.name}' is nonlinear with its current parameters; "
                'choose another integrator, e.g. rk3_rt, ab3 or rtam2 (real time) or rk4 '
                '(offline)')

    def matrices(self, model, h):
        """
        Return ``(Phi, Gamma)`` of ``model`` for frame length ``h``.

        They are cached for the last ``(model, h)`` pair (the model compared by
        identity) and recomputed when either changes or after :meth:`reset`.
        """
        cache = self._cache
        if cache is None or cache[0] is not model or cache[1] != h:
            # Imported here: scipy.linalg takes 0.3 s to load, which every
            # plant node and simulate run paid at start-up, zoh or not.
            from scipy.linalg import expm
            a, b = (np.asarray(m, dtype=float) for m in model.matrices()[:2])
            n, m = b.shape
            augmented = np.zeros((n + m, n + m))
            augmented[:n, :n] = a * h
            augmented[:n, n:] = b * h
            exponential = expm(augmented)
            cache = self._cache = (model, h, exponential[:n, :n], exponential[:n, n:])
        return cache[2], cache[3]

    def step(self, model, t, x, h, u_at):
        """Advance one frame (see :meth:`Integrator.step`) with ``u`` held at ``u_at(0)``."""
        self.check(model)
        phi, gamma = self.matrices(model, h)
        return phi @ np.asarray(x, dtype=float) + gamma @ np.asarray(u_at(0.0), dtype=float)

    def characteristic_polynomial(self, z):
        """Return ``zeta - exp(z)``: each mode is multiplied by ``exp(lambda T)``."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        return np.stack([np.ones_like(z), -np.exp(z)], axis=-1)
