"""
The plant model interface: data plus ``f(t, x, u)`` and ``y = g(t, x, u)``.

A model is built from validated SI parameters.  It names its states, inputs
and outputs, gives the state derivative ``f`` and the outputs ``g``, its
initial state, and a ``constrain`` hook that keeps the state physical after
every step (a tank level never below zero, never above the rim).  Linear
models also give ``A, B, C, D``; every model can be linearised.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from dynsim_ros.params.spec import Param, validate_all
import numpy as np
from numpy.typing import ArrayLike, NDArray


def input_limit(name: str, default: float, unit: str, what: str) -> Param:
    """
    Return the spec of parameter ``max_<name>``: the largest sample of input ``name``.

    A physical actuator has limits, so every input of a shipped plant has a
    finite range; a sample outside it is refused by the plant node.
    """
    return Param(f'max_{name}', default, f'largest allowed {what} sample of input {name}',
                 unit=unit, minimum=0.0, min_exclusive=True)


class Model:
    """
    Base class of every plant model.

    Subclasses set ``name`` and ``parameters`` (a tuple of
    :class:`dynsim_ros.params.spec.Param`), set ``state_names``, ``input_names``
    and ``output_names`` in :meth:`configure` (they may depend on the
    parameters) and implement :meth:`f`, :meth:`g` and :meth:`initial_state`.

    Subclasses also give the SI unit of every state, input and output in
    ``units``, a mapping from the signal's name to a unit string written as
    the parameters' units are (``'m'``, ``'m^3/s'``, ``'N'``, ``'rad/s'``,
    ``'m/s^2'``; angles in ``'rad'``).  A model whose names depend on its
    parameters may set it per instance in :meth:`configure`; ``lti`` leaves
    it empty, so its signals are unitless.  Read a unit with :meth:`unit`,
    which gives ``''`` for a name without one.

    Parameters
    ----------
    **values
        Parameter values by name; missing ones take their defaults.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For an unknown parameter or a value that is not allowed.

    """

    name: str = ''
    parameters: tuple[Param, ...] = ()
    #: Whether ``f`` and ``g`` are linear in ``x`` and ``u`` (enables ``zoh``).
    linear: bool = False
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    #: Allowed range of each input sample, by input name (see :meth:`input_range`).
    input_ranges: dict[str, tuple[float, float]] = {}
    #: SI unit of each state, input and output, by name; default none (see :meth:`unit`).
    units: dict[str, str] = {}
    #: Whether the model steps itself (``do_step(t, h, u)``, a Co-Simulation
    #: FMU): only the integrator ``fmu_cosimulation`` runs it.
    cosimulation: bool = False
    #: Model time [s] at which the plant stops advancing; None: never.
    stop_time: float | None = None
    #: The validated parameter values, by name (:func:`dynsim_ros.params.spec.validate_all`).
    params: dict[str, Any]

    def __init__(self, **values: Any) -> None:
        self.parameters = self.parameter_specs(values)
        self.params = validate_all(self.parameters, values)
        self.configure()

    @classmethod
    def parameter_specs(cls, values: Mapping[str, Any] | None = None) -> tuple[Param, ...]:
        """
        Return the parameter specifications of a model built from ``values``.

        Most models have the fixed ``parameters``; a model whose parameters
        depend on some values (``fmu``: on ``fmu_path``) overrides this, and
        a model's ``parameters`` are then its own.  Settings code asks this,
        not ``parameters``, what a plant's parameters are.

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            When the values that decide the parameters are not allowed.

        """
        return tuple(cls.parameters)

    @classmethod
    def setting_defaults(cls, values: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """
        Return the plant node settings this model prefers by default, by name.

        Default: none (the node's own defaults).  A Co-Simulation FMU prefers
        the integrator ``fmu_cosimulation``.
        """
        return {}

    def configure(self) -> None:
        """Derive internal quantities from ``self.params``; may raise ParameterError."""

    def succeed(self, previous: Model) -> Model:
        """
        Return the model to use in place of ``previous`` at a run-time change.

        Default: this one.  A model that keeps state of its own (a
        Co-Simulation FMU) instead passes its new parameter values to
        ``previous`` and returns it, so the run continues.
        """
        return self

    def f(self, t: float, x: NDArray[np.float64],
          u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the state derivative ``dx/dt`` at time ``t`` (seconds)."""
        raise NotImplementedError

    def g(self, t: float, x: NDArray[np.float64],
          u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the outputs, in ``output_names`` order."""
        raise NotImplementedError

    def initial_state(self) -> NDArray[np.float64]:
        """Return the initial state as a new float array."""
        raise NotImplementedError

    def constrain(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``x`` projected onto the physical state set (default: unchanged)."""
        return x

    def summary(self) -> str:
        """Return what a start-up line should add about this model (default ``''``)."""
        return ''

    def input_range(self, name: str) -> tuple[float, float]:
        """
        Return the allowed ``(low, high)`` of one input's samples.

        Every shipped plant gives finite physical limits, set by its
        ``max_<input>`` parameters (:func:`input_limit`); a subclass without
        an entry in ``input_ranges`` is unbounded.
        """
        return self.input_ranges.get(name, (-np.inf, np.inf))

    def unit(self, name: str) -> str:
        """Return the SI unit of a state, input or output, or ``''`` if it has none."""
        return self.units.get(name, '')

    def health(self, x: NDArray[np.float64]) -> list[str]:
        """
        Return notes on the model's condition, e.g. ``['tank 1 empty']``.

        Non-finite states are detected by the caller; this reports physical
        conditions a user should know about.  Default: nothing to report.
        """
        return []

    def matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                                NDArray[np.float64]]:
        """
        Return ``(A, B, C, D)`` of a linear model.

        Raises
        ------
        TypeError
            For a nonlinear model.

        """
        raise TypeError(f"model '{self.name}' is nonlinear and has no A, B, C, D")

    def linearize(self, x: ArrayLike | None = None, u: ArrayLike | None = None,
                  t: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Return ``(A, B)``: the Jacobians of ``f`` about ``(x, u)``.

        Linear models return their exact matrices; others use central
        differences with a step scaled to each variable.  ``x`` defaults to the
        initial state and ``u`` to zero inputs.
        """
        if self.linear:
            a, b, _, _ = self.matrices()
            return a, b
        x0 = self.initial_state() if x is None else np.asarray(x, float)
        u0 = np.zeros(len(self.input_names)) if u is None else np.asarray(u, float)
        return (_jacobian(lambda v: self.f(t, v, u0), x0),
                _jacobian(lambda v: self.f(t, x0, v), u0))


def _jacobian(fun: Callable[[NDArray[np.float64]], ArrayLike],
              v: ArrayLike) -> NDArray[np.float64]:
    """Central-difference Jacobian of ``fun`` at ``v``."""
    v = np.asarray(v, float)
    f0 = np.asarray(fun(v), float)
    jac = np.zeros((f0.size, v.size))
    for j in range(v.size):
        h = 1e-6 * max(1.0, abs(v[j]))
        vp, vm = v.copy(), v.copy()
        vp[j] += h
        vm[j] -= h
        jac[:, j] = (np.asarray(fun(vp), float) - np.asarray(fun(vm), float)) / (2 * h)
    return jac
