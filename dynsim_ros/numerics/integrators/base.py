"""
The fixed-step integrator interface.

An integrator advances a model's state by one frame of length ``T``.  It
asks for its inputs through ``u_at(c)``, the input to use at ``t + c T``
(``c`` in [0, 1]); the input policy decides what that is.  Each method
declares its order and its stage times; it is real-time compatible when no
stage needs an input from the end of the frame, the moment its result is due.

Each method also gives the characteristic polynomial of one step applied to
the test equation ``x' = lambda x``, from which
:mod:`dynsim_ros.numerics.integrators.stability` judges a step size.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # the models are a lower layer; imported for the annotations only
    from dynsim_ros.models.base import Model


class IntegratorError(ValueError):
    """An integrator cannot be used as asked (e.g. ``zoh`` on a nonlinear model)."""


class Integrator:
    """
    Base class of every fixed-step integrator.

    Subclasses set ``name``, ``order`` and ``stage_times`` and implement
    :meth:`step` and :meth:`characteristic_polynomial`.  Multistep methods
    keep history; :meth:`reset` clears it.

    ``stage_times`` describes the NEXT call of :meth:`step`: a multistep
    method that is still starting reports its starter's stage times, so a
    caller must read it before every step (the ``subframe`` policy records an
    input sample at each of them).
    """

    name: str = ''
    #: Global order of accuracy for smooth problems and exact inputs.
    order: int = 0
    #: Times within a frame, as fractions of it, at which inputs are sampled.
    stage_times: tuple[float, ...] = (0.0,)
    #: Whether the method keeps past derivatives between frames.
    multistep: bool = False
    #: Derivative evaluations per frame in steady state (a multistep method's starter aside).
    evaluations: int = 1
    #: Whether the method lets the model step itself (``model.cosimulation``).
    steps_model: bool = False

    def __init__(self) -> None:
        self.reset()

    @property
    def realtime_compatible(self) -> bool:
        """Whether every stage's input is sampled before the frame's result is due."""
        return all(c < 1.0 for c in self.stage_times)

    def reset(self) -> None:
        """Forget all history (multistep methods restart with their starter)."""

    def check(self, model: Model) -> None:
        """
        Raise :class:`IntegratorError` when this method cannot integrate ``model``.

        A model that steps itself (a Co-Simulation FMU) takes only a method
        that lets it (``fmu_cosimulation``), and such a method only such a
        model.  Subclasses that refine the check call this one first.
        """
        if getattr(model, 'cosimulation', False) and not self.steps_model:
            raise IntegratorError(
                f"plant '{model.name}' is a Co-Simulation FMU, which steps itself with its "
                f"own solver: use integrator 'fmu_cosimulation', not '{self.name}'")
        if self.steps_model and not getattr(model, 'cosimulation', False):
            raise IntegratorError(
                f"integrator '{self.name}' steps Co-Simulation FMUs only; plant "
                f"'{model.name}' is integrated by the host: choose another integrator")

    def step(self, model: Model, t: float, x: NDArray[np.float64], h: float,
             u_at: Callable[[float], NDArray[np.float64]]) -> NDArray[np.float64]:
        """
        Advance ``x`` from ``t`` to ``t + h``.

        Parameters
        ----------
        model : dynsim_ros.models.base.Model
            Gives ``f(t, x, u)``.
        t : float
            Frame start time [s].
        x : numpy.ndarray
            State at ``t``.
        h : float
            Frame length [s].
        u_at : callable
            ``u_at(c)`` returns the input vector to use at ``t + c h``.

        Returns
        -------
        numpy.ndarray
            The state at ``t + h``.

        """
        raise NotImplementedError

    def characteristic_polynomial(self, z: ArrayLike) -> NDArray[np.complex128]:
        """
        Return the characteristic polynomial of the method on ``x' = lambda x``.

        Parameters
        ----------
        z : array_like
            Values of ``lambda h`` (complex), one-dimensional.

        Returns
        -------
        numpy.ndarray
            Shape ``(len(z), k + 1)``: for each ``z`` the coefficients, highest
            power first, of the polynomial in ``zeta`` whose roots are the
            method's amplification factors (``x(n) ~ zeta^n``).  The step is
            stable when every root has ``|zeta| <= 1``.

        """
        raise NotImplementedError(f"integrator '{self.name}' declares no stability region")
