"""
Explicit Adams-Bashforth multistep methods AB-2, AB-3 and AB-4.

AB-k advances with the derivatives of the last ``k`` frame starts,
``x(n+1) = x(n) + T sum_j BETA[j] f(n-j)``: one derivative evaluation per
frame, using only the frame-start input (stage time 0), so it is real-time
compatible.

Starting: the first ``k - 1`` frames (after construction, :meth:`reset`, or a
change of the step size) have too little history, so they are taken with
the real-time RK-3 (``rk3_rt``, stages 0, 1/3, 2/3).  Its local error is
O(T^4) and a one-off local error ``e`` adds O(e) to the global error, so the
starter keeps the global order of AB-2, AB-3 and AB-4; and like AB it never
needs an input from the end of the frame.  While starting, ``stage_times``
reports the starter's stage times (it always describes the next frame); in
steady state it is ``(0.0,)``.

A change of ``T`` is noticed only inside :meth:`AdamsBashforth.step`, after
the caller has read ``stage_times``; a caller that changes the step size and
records inputs only at the announced times (the ``subframe`` policy) should
call :meth:`AdamsBashforth.reset` when it does.
"""

from dynsim_ros.numerics.integrators.base import Integrator
from dynsim_ros.numerics.integrators.runge_kutta import RealTimeRK3
import numpy as np


class AdamsBashforth(Integrator):
    """
    Generic AB-k step driven by the class's coefficients ``BETA``.

    ``BETA[j]`` multiplies ``f(n-j)``, the derivative at the start of the
    frame ``j`` frames back; ``k = len(BETA)``.  The history is valid for
    consecutive frames of one step size of one model.
    """

    BETA = (1.0,)
    multistep = True
    #: The method that takes the first ``k - 1`` frames.
    starter = RealTimeRK3

    def __init__(self):
        self._starter = self.starter()
        super().__init__()

    def reset(self):
        """Forget the derivative history: the next ``k - 1`` frames use the starter."""
        self._history = []
        self._h = None

    @property
    def starting(self):
        """Whether the next frame is taken by the starter."""
        return len(self._history) < len(self.BETA) - 1

    @property
    def stage_times(self):
        """Return the next frame's stage times: the starter's, or ``(0.0,)``."""
        return self._starter.stage_times if self.starting else (0.0,)

    def step(self, model, t, x, h, u_at):
        """Advance one frame (see :meth:`Integrator.step`); restart if ``h`` changed."""
        if h != self._h:
            self.reset()
            self._h = h
        x = np.asarray(x, dtype=float)
        f_n = np.asarray(model.f(t, x, u_at(0.0)), dtype=float)
        if self.starting:
            x_next = self._starter.step(model, t, x, h, u_at)
        else:
            derivatives = [f_n] + self._history
            x_next = x + h * sum(b * f for b, f in zip(self.BETA, derivatives))
        self._history = ([f_n] + self._history)[:len(self.BETA) - 1]
        return x_next

    def characteristic_polynomial(self, z):
        """
        Return ``rho(zeta) - z sigma(zeta)`` for each ``z``.

        On ``x' = lambda x``: ``zeta^k - zeta^(k-1) - z sum_j BETA[j] zeta^(k-1-j)``.
        """
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        k = len(self.BETA)
        poly = np.zeros((len(z), k + 1), dtype=complex)
        poly[:, 0] = 1.0
        poly[:, 1] = -1.0
        for j, b in enumerate(self.BETA):
            poly[:, j + 1] -= z * b
        return poly


class AB2(AdamsBashforth):
    """AB-2: ``x(n+1) = x(n) + T (3 f(n) - f(n-1)) / 2``; starter ``rk3_rt``."""

    name = 'ab2'
    order = 2
    BETA = (3 / 2, -1 / 2)


class AB3(AdamsBashforth):
    """AB-3: ``x(n+1) = x(n) + T (23 f(n) - 16 f(n-1) + 5 f(n-2)) / 12``; starter ``rk3_rt``."""

    name = 'ab3'
    order = 3
    BETA = (23 / 12, -16 / 12, 5 / 12)


class AB4(AdamsBashforth):
    """AB-4: ``T (55 f(n) - 59 f(n-1) + 37 f(n-2) - 9 f(n-3)) / 24``; starter ``rk3_rt``."""

    name = 'ab4'
    order = 4
    BETA = (55 / 24, -59 / 24, 37 / 24, -9 / 24)
