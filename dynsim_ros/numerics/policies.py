"""
Input policies: what input an integrator stage gets in a stream of samples.

In a node the input is a stream of samples, not a function.  Each frame
``n`` (start ``t_n``, length ``h``) the caller opens the frame with
:meth:`InputPolicy.begin_frame`, records the samples the policy asks for
(at the fractions of the frame given by :meth:`InputPolicy.sample_times`)
with :meth:`InputPolicy.record`, then the integrator calls
:meth:`InputPolicy.input_at` for each stage time ``c``.

- ``hold``: the frame-start sample for every stage (a zero-order hold).
- ``subframe``: the sample taken at ``t_n + c h`` itself; only for
  real-time-compatible methods, whose stages never need the frame end.
- ``extrapolate_linear`` / ``extrapolate_quadratic``: a polynomial through
  the last two / three frame-start samples, evaluated at ``c``.
- ``delay``: the input one frame late, linearly interpolated between the
  last two frame-start samples, so every value used is in the past.
- ``exact`` (offline only): the known input function at ``t_n + c h``; a
  stage at the frame end takes its value just before ``t_n + h``, so a step
  on the frame grid is not felt by the frame that ends at it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from dynsim_ros.numerics.integrators import INTEGRATORS
from dynsim_ros.params.spec import lookup
import numpy as np
from numpy.typing import ArrayLike, NDArray

#: An input as a known function of time: ``function(t)`` is the input vector at ``t`` [s].
InputFunction = Callable[[float], ArrayLike]


class PolicyError(ValueError):
    """A policy that cannot serve the chosen integrator; the message says why."""


class Stages(Protocol):
    """
    What a policy asks of an integrator: its name and stage times.

    An :class:`~dynsim_ros.numerics.integrators.base.Integrator` is one; so is
    the stand-in of a frame of sub-steps (:class:`dynsim_ros.numerics.simulation.Simulation`).
    """

    @property
    def name(self) -> str:
        """Return the method's name."""

    @property
    def stage_times(self) -> tuple[float, ...]:
        """Return the fractions of the frame at which the next step samples inputs."""

    @property
    def realtime_compatible(self) -> bool:
        """Return whether no stage needs an input from the end of the frame."""


class InputPolicy:
    """Base class: keeps the last three frame-start samples."""

    name: str = ''

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self._history: list[NDArray[np.float64]] = []
        self._frame: dict[float, NDArray[np.float64]] = {}
        self._t = 0.0
        self._h = 0.0

    def check(self, integrator: Stages) -> None:
        """Raise :class:`PolicyError` when this policy cannot serve ``integrator``."""

    def sample_times(self, integrator: Stages) -> tuple[float, ...]:
        """Return the fractions of the frame at which samples must be recorded."""
        return (0.0,)

    def begin_frame(self, t: float, h: float) -> None:
        """Open the frame starting at ``t`` [s] of length ``h`` [s]."""
        self._t, self._h = t, h
        self._frame = {}

    def record(self, c: float, u: ArrayLike) -> None:
        """Record the input sample taken at ``t_n + c h``."""
        u = np.array(u, dtype=float)
        self._frame[c] = u
        if c == 0.0:
            self._history = [u] + self._history[:2]

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the input for the stage at ``t_n + c h``."""
        raise NotImplementedError


class Hold(InputPolicy):
    """Zero-order hold of the frame-start sample."""

    name = 'hold'

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the frame-start sample."""
        return self._history[0]


class Subframe(InputPolicy):
    """Each stage uses the sample taken at its own stage time."""

    name = 'subframe'

    def check(self, integrator: Stages) -> None:
        """Refuse a method with a stage at the frame end (real-time incompatible)."""
        if not integrator.realtime_compatible:
            others = [f"'{name}'" for name in STREAM_POLICIES if name != self.name]
            compatible = [name for name, cls in INTEGRATORS.items() if cls().realtime_compatible]
            raise PolicyError(
                "input policy 'subframe' needs a real-time-compatible integrator, but "
                f"'{integrator.name}' has a stage at the end of the frame "
                f"(stage times {', '.join(f'{c:g}' for c in integrator.stage_times)}), "
                'whose input sample does not exist yet when the result is due; use '
                f"{', '.join(others[:-1])} or {others[-1]} with it, or a compatible method "
                f"({', '.join(compatible)})")

    def sample_times(self, integrator: Stages) -> tuple[float, ...]:
        """Return the integrator's stage times."""
        return tuple(sorted(set(integrator.stage_times) | {0.0}))

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the sample taken at this stage time."""
        return self._frame[c]


class ExtrapolateLinear(InputPolicy):
    """Straight line through the last two frame-start samples."""

    name = 'extrapolate_linear'

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the linear extrapolation to ``t_n + c h``."""
        u = self._history
        if len(u) < 2:
            return u[0]
        return u[0] + c * (u[0] - u[1])


class ExtrapolateQuadratic(InputPolicy):
    """Parabola through the last three frame-start samples."""

    name = 'extrapolate_quadratic'

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the quadratic extrapolation to ``t_n + c h``."""
        u = self._history
        if len(u) < 3:
            return u[0] if len(u) < 2 else u[0] + c * (u[0] - u[1])
        d1 = u[0] - u[1]
        d2 = u[0] - 2.0 * u[1] + u[2]
        return u[0] + c * d1 + 0.5 * c * (c + 1.0) * d2


class Delay(InputPolicy):
    """The input one frame late, interpolated between the last two samples."""

    name = 'delay'

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the input at ``t_n + c h - h``."""
        u = self._history
        if len(u) < 2:
            return u[0]
        return u[1] + c * (u[0] - u[1])


class Exact(InputPolicy):
    """
    Offline only: the known input function sampled at each stage time.

    A stage at the end of the frame (``c = 1``) takes ``function.before(t)``,
    the input just before ``t``, when the function has that attribute (the
    offline input functions do): the frame covers ``[t_n, t_n + h)``, so a
    step at ``t_n + h`` belongs to the next frame, as with the stream
    policies, and the method keeps its order.

    Parameters
    ----------
    function : callable
        ``function(t)`` returns the input vector at time ``t``; optionally
        ``function.before(t)`` the input just before ``t``.

    """

    name = 'exact'

    def __init__(self, function: InputFunction) -> None:
        self._function = function
        self._before = getattr(function, 'before', function)
        super().__init__()

    def sample_times(self, integrator: Stages) -> tuple[float, ...]:
        """Return no times: nothing needs recording."""
        return ()

    def input_at(self, c: float) -> NDArray[np.float64]:
        """Return the input function at ``t_n + c h`` (just before it at the frame end)."""
        function = self._before if c >= 1.0 else self._function
        return np.asarray(function(self._t + c * self._h), dtype=float)


#: Policies a node can use (all but ``exact``), by name.
STREAM_POLICIES: dict[str, type[InputPolicy]] = {cls.name: cls for cls in (
    Hold, Subframe, ExtrapolateLinear, ExtrapolateQuadratic, Delay)}
#: Every policy by name: the stream policies and ``exact`` (offline only).
POLICIES: dict[str, type[InputPolicy]] = {**STREAM_POLICIES, Exact.name: Exact}
POLICY_NAMES = tuple(POLICIES)
#: The policy of a plant node (and of ``advise``) unless another is chosen.
DEFAULT_POLICY = Hold.name


def make_policy(name: str, function: InputFunction | None = None) -> InputPolicy:
    """
    Return a new input policy called ``name``.

    ``exact`` needs ``function``, the input as a function of time.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the valid ones), or ``exact``
        without a function.

    """
    cls = lookup(POLICIES, name, 'input policy', 'policies')
    if cls is not Exact:
        return cls()
    if function is None:
        raise ValueError("input policy 'exact' needs the input as a known function "
                         'of time (offline only); a node uses one of '
                         + ', '.join(STREAM_POLICIES))
    return Exact(function)
