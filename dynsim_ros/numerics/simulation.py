"""
A fixed-step simulation: one model, one integrator, one input policy.

The same object serves the offline ``simulate`` command and the plant node,
so both produce the same numbers frame for frame.  Simulated time is
``t0 + n h``, computed from the frame count, never accumulated.  A model
with a stop time (an FMU's ``DefaultExperiment stopTime``) ends at the last
frame not after it (:attr:`Simulation.end_frame`); it does not advance
beyond.

Sub-stepping: with ``substeps = k`` each frame is integrated as ``k`` steps
of ``h / k`` (the state constrained after each), so the physics can run
finer than the frames are published.  Inputs still belong to the frame: the
policy is opened once per frame and each inner stage at ``t_n + (j + c) h / k``
asks it for the frame fraction ``(j + c) / k``.  With ``hold`` (or ``exact``)
and inputs that change at frame boundaries, a frame of ``k`` sub-steps gives
the numbers of ``k`` frames of step ``h / k``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # imported for the annotations only (no import at run time)
    from dynsim_ros.models.base import Model
    from dynsim_ros.numerics.integrators.base import Integrator
    from dynsim_ros.numerics.policies import InputPolicy, Stages

#: What :meth:`Simulation.snapshot` returns: the state, the frame count and copies of
#: the integrator's and the policy's attributes.
Snapshot = tuple[NDArray[np.float64], int, dict[str, Any], dict[str, Any]]


class Simulation:
    """
    Step a model frame by frame.

    Parameters
    ----------
    model : dynsim_ros.models.base.Model
        The plant.
    integrator : dynsim_ros.numerics.integrators.base.Integrator
        The method; checked against the model.
    policy : dynsim_ros.numerics.policies.InputPolicy
        How stage inputs are made from samples; checked against the method.
    step_size : float
        Frame length ``h`` [s].
    t0 : float
        Simulated time of frame 0 [s].
    substeps : int
        Integration steps per frame, each of ``step_size / substeps``.

    """

    def __init__(self, model: Model, integrator: Integrator, policy: InputPolicy,
                 step_size: float, t0: float = 0.0, substeps: int = 1) -> None:
        integrator.check(model)
        policy.check(integrator)
        if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
            raise ValueError(f'substeps = {substeps!r} is not allowed: a whole number >= 1')
        self.model = model
        self.integrator = integrator
        self.policy = policy
        self.step_size = float(step_size)
        self.substeps = int(substeps)
        self.t0 = float(t0)
        self.reset()

    @property
    def end_frame(self) -> int | None:
        """
        Return the index of the model's last frame, or None when it has no stop time.

        The last frame time ``n h`` not after the stop time, by the rounding
        rule of :func:`dynsim_ros.numerics.open_loop.whole_frames`.
        """
        stop = getattr(self.model, 'stop_time', None)
        if stop is None:
            return None
        from dynsim_ros.numerics.open_loop import whole_frames
        return max(whole_frames(stop, self.step_size)[0], 0)

    @property
    def finished(self) -> bool:
        """Return whether the simulation has reached the model's stop time."""
        end = self.end_frame
        return end is not None and self.n >= end

    @property
    def inner_step(self) -> float:
        """Return the integration step ``step_size / substeps`` [s]."""
        return self.step_size / self.substeps

    @property
    def t(self) -> float:
        """Return the simulated time of the current frame [s]."""
        return self.t0 + self.n * self.step_size

    def reset(self, t0: float | None = None) -> None:
        """Return to the initial state; clear integrator and input history."""
        if t0 is not None:
            self.t0 = float(t0)
        self.n = 0
        self.x = self.model.constrain(np.asarray(self.model.initial_state(), dtype=float))
        self.integrator.reset()
        self.policy.reset()

    def sample_times(self) -> tuple[float, ...]:
        """Return the fractions of the next frame at which inputs are sampled."""
        if self.substeps == 1:
            return self.policy.sample_times(self.integrator)
        return self.policy.sample_times(_InnerStages(self.integrator, self.substeps))

    def advance(self, sample: Callable[[float], ArrayLike]) -> None:
        """
        Run one frame.

        Parameters
        ----------
        sample : callable
            ``sample(c)`` returns the input sample taken at ``t + c h`` for
            each ``c`` in :meth:`sample_times` (a node passes the latest
            values received; offline, the input function).

        Raises
        ------
        ValueError
            When the simulation has reached the model's stop time.

        """
        if self.finished:
            raise ValueError(f'the model stops at its stop time, t = '
                             f'{self.model.stop_time:g} s; it does not advance beyond it')
        h = self.step_size
        t = self.t0 + self.n * h
        policy = self.policy
        policy.begin_frame(t, h)
        k = self.substeps
        if k == 1:
            for c in policy.sample_times(self.integrator):
                policy.record(c, sample(c))
            x = self.integrator.step(self.model, t, self.x, h, policy.input_at)
            self.x = self.model.constrain(np.asarray(x, dtype=float))
            self.n += 1
            return
        for c in self.sample_times():
            policy.record(c, sample(c))
        inner = h / k
        x = self.x
        for j in range(k):
            x = self.integrator.step(self.model, t + j * inner, x, inner,
                                     _sub_step_input(policy, j, k))
            x = self.model.constrain(np.asarray(x, dtype=float))
        self.x = x
        self.n += 1

    def snapshot(self) -> Snapshot:
        """Return everything :meth:`advance` changes, for :meth:`restore` (cheap)."""
        return self.x, self.n, _attributes(self.integrator), _attributes(self.policy)

    def restore(self, snapshot: Snapshot) -> None:
        """Go back to a :meth:`snapshot` of this simulation (same integrator and policy)."""
        self.x, self.n, integrator, policy = snapshot
        for obj, saved in ((self.integrator, integrator), (self.policy, policy)):
            state = vars(obj)
            state.clear()
            state.update(_copied(saved))

    def outputs(self, u: ArrayLike) -> NDArray[np.float64]:
        """Return the model outputs at the current frame for input ``u``."""
        return np.asarray(self.model.g(self.t, self.x, np.asarray(u, dtype=float)), float)

    def derivative(self, u: ArrayLike) -> NDArray[np.float64]:
        """Return ``f(t, x, u)`` at the current frame."""
        return np.asarray(self.model.f(self.t, self.x, np.asarray(u, dtype=float)), float)

    def replace(self, model: Model | None = None, integrator: Integrator | None = None,
                policy: InputPolicy | None = None) -> None:
        """
        Use a new model, integrator and/or policy from the next frame on.

        The state and the time stay.  The combination in force afterwards is
        checked as a whole (so a model and the only method that can integrate
        it may change together); a new model clears the integrator's history.
        A new model first takes over from the one in use
        (:meth:`dynsim_ros.models.base.Model.succeed`).
        """
        model = self.model if model is None else model
        integrator = self.integrator if integrator is None else integrator
        policy = self.policy if policy is None else policy
        integrator.check(model)
        policy.check(integrator)
        if model is not self.model:
            model = model.succeed(self.model)
        if model is not self.model:
            integrator.reset()
        self.model, self.integrator, self.policy = model, integrator, policy

    def replace_model(self, model: Model) -> None:
        """Use ``model`` from the next frame on, keeping the state and the time."""
        self.replace(model=model)

    def replace_integrator(self, integrator: Integrator) -> None:
        """Use ``integrator`` from the next frame on, keeping the state and the time."""
        self.replace(integrator=integrator)


def _sub_step_input(policy: InputPolicy, j: int,
                    k: int) -> Callable[[float], NDArray[np.float64]]:
    """Return ``u_at(c)`` of sub-step ``j`` of ``k``: the input at frame part ``(j + c) / k``."""
    return lambda c: policy.input_at((j + c) / k)


def _attributes(obj: object) -> dict[str, Any]:
    """
    Return a copy of the attributes of an integrator or policy, enough to restore it.

    :meth:`Simulation.advance` replaces ``x`` and every attribute the
    integrators and policies keep (histories are new lists, caches new
    tuples) except the entries of a policy's per-frame dict, so a copy of
    the attribute dict with its lists and dicts copied one level is enough.
    """
    return _copied(vars(obj))


def _copied(state: Mapping[str, Any]) -> dict[str, Any]:
    """Return ``state`` with its lists and dicts copied one level."""
    return {k: v.copy() if isinstance(v, (list, dict)) else v for k, v in state.items()}


class _InnerStages:
    """
    The stage times of a frame of ``k`` sub-steps, as fractions of the frame.

    Stands for the integrator when a policy asks which samples a frame needs
    (``subframe`` samples at every stage time): ``(j + c) / k`` for each
    sub-step ``j`` and each of the integrator's stage times ``c`` and 0 (a
    multistep method that is starting reports its starter's times, which
    include its steady ones).
    """

    def __init__(self, integrator: Stages, k: int) -> None:
        self.name = integrator.name
        self.realtime_compatible = integrator.realtime_compatible
        times = set(integrator.stage_times) | {0.0}
        self.stage_times = tuple(sorted({(j + c) / k for j in range(k) for c in times}))
