"""
RTAM-2, the real-time second-order predictor-corrector (after R. M. Howe).

Each frame evaluates the derivative at the frame start, ``f(n) = f(t_n,
x(n), u(t_n))``, predicts the state at the half frame by Adams-Bashforth
extrapolation of ``f`` and corrects with the midpoint rule::

    x(n+1/2) = x(n) + (T/2) (5/4 f(n) - 1/4 f(n-1))
    x(n+1)   = x(n) + T f(t_n + T/2, x(n+1/2), u(t_n + T/2))

The predictor integrates the straight line through ``f(n-1)`` and ``f(n)``
over the first half frame: ``int_0^(T/2) (f(n) + s (f(n) - f(n-1)) / T) ds =
(T/2) (f(n) + (f(n) - f(n-1)) / 4)``.  Its local error is O(T^3), which the
corrector multiplies by ``T``; the midpoint rule itself is second order.

Stage times are 0 and 1/2 (inputs ``u(n)`` and ``u(n+1/2)``), so the method
is real-time compatible.  Starter: the first frame (after construction,
:meth:`RTAM2.reset` or a change of step size) has no ``f(n-1)`` and uses
``f(n)`` in its place, ``x(n+1/2) = x(n) + (T/2) f(n)``, which is exactly the
RK-2 midpoint method, with the same stage times; its one-off O(T^3) local
error keeps the global order 2.

On ``x' = lambda x`` (``z = lambda T``) one frame gives
``x(n+1) = (1 + z + 5 z^2/8) x(n) - (z^2/8) x(n-1)``, so the characteristic
polynomial is ``zeta^2 - (1 + z + 5 z^2/8) zeta + z^2/8``.  On the negative
real axis a root reaches ``zeta = 1`` at ``z = -2`` (``zeta = 1`` needs
``z + z^2/2 = 0``); no root crosses through ``zeta = -1`` (that needs
``2 + z + 3 z^2/4 = 0``, which has no real root), and a complex pair on the
unit circle needs ``z^2/8 = 1``, where the roots are real.  So the real-axis
limit is ``T <= 2 tau`` for ``x' = -x/tau``, the same as Euler and RK-2.
"""

from dynsim_ros.numerics.integrators.base import Integrator
import numpy as np


class RTAM2(Integrator):
    """Howe's real-time AB-2 predictor / midpoint corrector; starter RK-2 midpoint."""

    name = 'rtam2'
    order = 2
    stage_times = (0.0, 0.5)
    multistep = True
    evaluations = 2
    #: Half-frame predictor weights of ``f(n)`` and ``f(n-1)``.
    PREDICTOR = (5 / 4, -1 / 4)
    #: The same for the first frame, which has no ``f(n-1)`` (midpoint method).
    STARTER = (1.0, 0.0)

    def reset(self):
        """Forget ``f(n-1)``: the next frame is a midpoint step."""
        self._f_previous = None
        self._h = None

    def step(self, model, t, x, h, u_at):
        """Advance one frame (see :meth:`Integrator.step`); restart if ``h`` changed."""
        if h != self._h:
            self.reset()
            self._h = h
        x = np.asarray(x, dtype=float)
        f_n = np.asarray(model.f(t, x, u_at(0.0)), dtype=float)
        if self._f_previous is None:
            a, b = self.STARTER
            f_previous = f_n
        else:
            a, b = self.PREDICTOR
            f_previous = self._f_previous
        x_half = x + 0.5 * h * (a * f_n + b * f_previous)
        self._f_previous = f_n
        return x + h * np.asarray(model.f(t + 0.5 * h, x_half, u_at(0.5)), dtype=float)

    def characteristic_polynomial(self, z):
        """Return ``zeta^2 - (1 + z + a z^2/2) zeta - b z^2/2``, ``(a, b) = PREDICTOR``."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        a, b = self.PREDICTOR
        return np.stack([np.ones_like(z), -(1.0 + z + 0.5 * a * z ** 2), -0.5 * b * z ** 2],
                        axis=-1)
