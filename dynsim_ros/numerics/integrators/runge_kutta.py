"""
Explicit Runge-Kutta methods, each defined by its Butcher tableau.

The coefficients are data: ``A`` (strictly lower triangular), weights ``B``
and nodes ``C``; one generic :class:`RungeKutta` step serves them all, and
the stability function ``R(z) = 1 + z B^T (I - z A)^-1 1`` follows from the
same tableau.

On a linear model (``x' = A x + B u``) the stages are linear in ``x`` and in
the stage inputs, so one step is ``x(n+1) = P x(n) + sum_i Q_i u_i``; the
matrices follow from the tableau once per model and step size
(:func:`affine_step`), and a frame is then one matrix product instead of
``s`` derivative evaluations: the same formula, rounded differently (a few
units in the last place).  Inputs that enter the model the same way (equal
columns of ``B``, like the table's force and disturbance) are summed first,
as the model's own ``f`` sums them, so two inputs that add up to a third give
the same numbers as the third alone.
"""

from dynsim_ros.numerics.integrators.base import Integrator
import numpy as np


def affine_step(a, b, tableau_a, tableau_b, tableau_c, h):
    """
    Return ``(P, Q)`` of one explicit Runge-Kutta step on ``x' = a x + b u``.

    Stage ``i`` has the derivative ``k_i = M_i x + sum_r N_ir u_r``; the step
    is ``x + h sum_i B_i k_i = P x + Q [u(c_1); u(c_2); ...]``, with one block
    of ``Q`` per distinct stage time, in the order of first appearance in
    ``tableau_c`` (stages at one time share one input).
    """
    n, m = b.shape
    s = len(tableau_b)
    ms, ns = [], []
    for i in range(s):
        xi = np.eye(n) + h * sum((tableau_a[i, j] * ms[j] for j in range(i)), np.zeros((n, n)))
        ui = [h * sum((tableau_a[i, j] * ns[j][r] for j in range(i)), np.zeros((n, m)))
              for r in range(s)]
        ms.append(a @ xi)
        ns.append([a @ ui[r] + (b if r == i else 0.0) for r in range(s)])
    p = np.eye(n) + h * sum(tableau_b[i] * ms[i] for i in range(s))
    times = list(dict.fromkeys(float(c) for c in tableau_c))
    q = np.hstack([h * sum(tableau_b[i] * ns[i][r] for i in range(s) for r in range(s)
                           if float(tableau_c[r]) == c) for c in times])
    return p, q


def input_sums(b):
    """
    Return the 0/1 matrix ``S`` that sums the inputs sharing a column of ``b``.

    ``b[:, j]`` equal for several ``j`` means those inputs act only through
    their sum: ``u @ S`` is that sum for each distinct column (in order of
    first appearance), and ``b @ u == (b @ S') (u @ S)`` with ``S'`` picking
    one column of each group.  Returns ``(S, first)``: ``first`` are the
    indices of the columns kept.
    """
    first, groups = [], []
    for j in range(b.shape[1]):
        for g, i in enumerate(first):
            if np.array_equal(b[:, i], b[:, j]):
                groups.append(g)
                break
        else:
            groups.append(len(first))
            first.append(j)
    sums = np.zeros((b.shape[1], len(first)))
    sums[np.arange(b.shape[1]), groups] = 1.0
    return sums, first


class RungeKutta(Integrator):
    """Explicit Runge-Kutta step driven by the class's Butcher tableau."""

    A = np.zeros((1, 1))
    B = np.array([1.0])
    C = np.array([0.0])

    def __init__(self):
        self._stage_times = tuple(float(c) for c in self.C)
        # Stage i: (its time, its row of A without the zeros above the diagonal).
        self._stages = [(float(c), self.A[i, :i].copy()) for i, c in enumerate(self.C)]
        self._distinct_times = tuple(dict.fromkeys(self._stage_times))
        super().__init__()

    @property
    def stage_times(self):
        """Return the tableau's nodes: the stage times within the frame."""
        return self._stage_times

    def reset(self):
        """Drop the cached linear update."""
        self._affine = None

    def step(self, model, t, x, h, u_at):
        """Advance one frame (see :meth:`Integrator.step`)."""
        if model.linear:
            cache = self._affine
            if cache is None or cache[0] is not model or cache[1] != h:
                cache = self._affine = (model, h) + self._affine_update(model, h)
            stacked = np.concatenate([x] + [u_at(c) for c in self._distinct_times])
            if cache[3] is not None:
                stacked = np.dot(stacked, cache[3])
            return np.dot(cache[2], stacked)
        k = np.empty((len(self.B), len(x)))
        for i, (c, row) in enumerate(self._stages):
            k[i] = model.f(t + c * h, x + h * (row @ k[:i]) if i else x, u_at(c))
        return x + h * (self.B @ k)

    @property
    def evaluations(self):
        """Return the number of stages: one derivative evaluation each."""
        return len(self.B)

    def _affine_update(self, model, h):
        """
        Return ``([P Q], S)``: ``x(n+1) = [P Q] ([x; u(c_1); ...] @ S)``.

        ``S`` (None when no two inputs share a column of ``B``) keeps ``x``
        and sums the inputs of each group at each stage time (:func:`input_sums`).
        """
        a, b = (np.asarray(m, dtype=float) for m in model.matrices()[:2])
        sums, first = input_sums(b)
        p, q = affine_step(a, b[:, first], self.A, self.B, self.C, h)
        update = np.hstack([p, q])
        if len(first) == b.shape[1]:
            return update, None
        n = len(p)
        blocks = [np.eye(n)] + [sums] * len(self._distinct_times)
        full = np.zeros((sum(m.shape[0] for m in blocks), sum(m.shape[1] for m in blocks)))
        row = col = 0
        for block in blocks:
            full[row:row + block.shape[0], col:col + block.shape[1]] = block
            row, col = row + block.shape[0], col + block.shape[1]
        return update, full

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
