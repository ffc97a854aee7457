"""
Explicit Runge-Kutta methods, each defined by its Butcher tableau.

The coefficients are data: ``A`` (strictly lower triangular), weights ``B``
and nodes ``C``; one generic :class:`RungeKutta` step serves them all, and
the stability function ``R(z) = 1 + z B^T (I - z A)^-1 1`` follows from the
same tableau.
"""

from dynsim_ros.numerics.integrators.base import Integrator
import numpy as np


class RungeKutta(Integrator):
    """Explicit Runge-Kutta step driven by the class's Butcher tableau."""

    A = np.zeros((1, 1))
    B = np.array([1.0])
    C = np.array([0.0])

    @property
    def stage_times(self):
        """Return the tableau's nodes: the stage times within the frame."""
        return tuple(float(c) for c in self.C)

    def step(self, model, t, x, h, u_at):
        """Advance one frame (see :meth:`Integrator.step`)."""
        k = np.zeros((len(self.B), len(x)))
        for i, c in enumerate(self.C):
            xi = x + h * (self.A[i, :i] @ k[:i]) if i else x
            k[i] = model.f(t + c * h, xi, u_at(c))
        return x + h * (self.B @ k)

    @property
    def evaluations(self):
        """Return the number of stages: one derivative evaluation each."""
        return len(self.B)

    @classmethod
    def stability_coefficients(cls):
        """
        Return the coefficients of ``R(z)``, lowest power first.

        ``A`` is strictly lower triangular, so ``(I - z A)^-1`` is the finite
        series ``sum_j (z A)^j`` and ``R(z) = 1 + sum_j z^(j+1) B^T A^j 1``,
        a polynomial of degree ``s`` (the number of stages).
        """
        coefficients = [1.0]
        v = np.ones(len(cls.B))
        for _ in range(len(cls.B)):
            coefficients.append(float(cls.B @ v))
            v = cls.A @ v
        return np.array(coefficients)

    def characteristic_polynomial(self, z):
        """Return ``zeta - R(z)`` for each ``z``: one step multiplies ``x`` by ``R(z)``."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        r = np.polyval(self.stability_coefficients()[::-1], z)
        return np.stack([np.ones_like(z), -r], axis=-1)


class Euler(RungeKutta):
    """RK-1, explicit Euler: ``x(n+1) = x(n) + T f(t_n, x(n), u(n))``."""

    name = 'euler'
    order = 1


class Midpoint(RungeKutta):
    """RK-2 modified Euler (midpoint); real-time compatible (stages 0, 1/2)."""

    name = 'rk2_midpoint'
    order = 2
    A = np.array([[0.0, 0.0], [0.5, 0.0]])
    B = np.array([0.0, 1.0])
    C = np.array([0.0, 0.5])


class Heun(RungeKutta):
    """RK-2 improved Euler (Heun); real-time incompatible (stages 0, 1)."""

    name = 'rk2_heun'
    order = 2
    A = np.array([[0.0, 0.0], [1.0, 0.0]])
    B = np.array([0.5, 0.5])
    C = np.array([0.0, 1.0])


class RealTimeRK3(RungeKutta):
    """Real-time RK-3 with stages 0, 1/3, 2/3; real-time compatible."""

    name = 'rk3_rt'
    order = 3
    A = np.array([[0.0, 0.0, 0.0], [1 / 3, 0.0, 0.0], [0.0, 2 / 3, 0.0]])
    B = np.array([0.25, 0.0, 0.75])
    C = np.array([0.0, 1 / 3, 2 / 3])


class KuttaRK3(RungeKutta):
    """Kutta's RK-3 with stages 0, 1/2, 1; real-time incompatible."""

    name = 'rk3'
    order = 3
    A = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [-1.0, 2.0, 0.0]])
    B = np.array([1 / 6, 2 / 3, 1 / 6])
    C = np.array([0.0, 0.5, 1.0])


class RK4(RungeKutta):
    """Classical RK-4 with stages 0, 1/2, 1/2, 1; real-time incompatible."""

    name = 'rk4'
    order = 4
    A = np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0],
                  [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    B = np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6])
    C = np.array([0.0, 0.5, 0.5, 1.0])
