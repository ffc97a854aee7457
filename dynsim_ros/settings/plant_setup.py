"""
The one plant setup: model, integrator, input policy and failsafe inputs, checked.

:func:`setup_plant` is the recipe every consumer follows (the plant node at
start and for a run-time change, ``simulate``, ``loop --offline`` and the
scenario check of the online loop), so a combination is refused with the
same message everywhere.  It checks, in this order: the model parameters,
the reserved topic names, the failsafe inputs (one per input, each within
its input's range), the integrator against the model and the policy
against the integrator (as the :class:`~dynsim_ros.numerics.simulation.Simulation`
it builds does, the one place of those two checks), then the step size's
stability, for the inner step ``step_size / substeps`` that the integrator
takes; it also gives the characteristic-root error at that step.

Operating point of the stability check: a nonlinear plant is linearised
about its initial state and the inputs in force at ``t = 0``.  For an
open-loop run with known input functions (``simulate``) those are the
functions at ``t = 0``; for a node and the loops they are the failsafe
inputs, which a node uses before its first sample (zeros by default).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from dynsim_ros.models import make_model
from dynsim_ros.models.base import Model
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.integrators.base import Integrator
from dynsim_ros.numerics.integrators.root_error import plant_root_error, RootErrorReport
from dynsim_ros.numerics.integrators.stability import (
    check_step, StabilityError, StabilityReport)
from dynsim_ros.numerics.open_loop import input_function
from dynsim_ros.numerics.policies import InputFunction, InputPolicy, make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.settings.plant import DEFAULTS, node_parameters, RESERVED_NAMES
import numpy as np
from numpy.typing import NDArray

#: Appended to the stability message when an unstable step runs anyway.
UNSTABLE_NOTE = ' (running anyway: allow_unstable is true)'


@dataclass(frozen=True)
class PlantSetup:
    """
    A checked plant: what :func:`setup_plant` returns.

    Attributes
    ----------
    plant : str
        The plant name (a key of :data:`dynsim_ros.models.MODELS`).
    model : dynsim_ros.models.base.Model
    integrator : dynsim_ros.numerics.integrators.base.Integrator
    policy : dynsim_ros.numerics.policies.InputPolicy
        The new core objects (a policy of the ``input_policy`` named).
    simulation : dynsim_ros.numerics.simulation.Simulation
        A new simulation of them at frame 0 (whose construction checks the
        integrator against the model and the policy against the integrator).
    step_size : float
        Frame length [s].
    report : dynsim_ros.numerics.integrators.stability.StabilityReport
        The stability verdict about the operating point, for the inner step
        ``step_size / substeps``.
    accuracy : dynsim_ros.numerics.integrators.root_error.RootErrorReport
        The characteristic-root error at the inner step about the same point.
    failsafe : numpy.ndarray
        The input vector before any sample (``failsafe_inputs`` or zeros).
    operating_input : numpy.ndarray
        The inputs the stability check linearised about.
    inputs : callable or None
        ``u(t)`` of an open-loop run, else None.
    substeps : int
        Integration steps per frame.

    """

    plant: str
    model: Model
    integrator: Integrator
    policy: InputPolicy
    simulation: Simulation
    step_size: float
    report: StabilityReport
    accuracy: RootErrorReport
    failsafe: NDArray[np.float64]
    operating_input: NDArray[np.float64]
    inputs: InputFunction | None = None
    substeps: int = 1

    @property
    def root_error(self) -> float | None:
        """Return the worst ``|e_lambda|`` at the step, or None without a nonzero eigenvalue."""
        return self.accuracy.root_error

    @property
    def warning(self) -> str:
        """Return the warning for an allowed unstable step, or ``''`` when stable."""
        if self.report.stable:
            return ''
        return inner_step_message(self.report.message, self.step_size,
                                  self.substeps) + UNSTABLE_NOTE


def inner_step_message(message: str, step_size: float, substeps: int) -> str:
    """
    Return a stability message about the inner step of ``substeps`` sub-steps.

    :func:`~dynsim_ros.numerics.integrators.stability.check_step` speaks of
    the step it checked; with sub-steps that is ``step_size / substeps``,
    and more sub-steps are one more way out.
    """
    if substeps == 1:
        return message
    prefix = 'step_size '
    if message.startswith(prefix):
        message = (f'the inner step step_size / substeps = {step_size:g} s / {substeps} = '
                   + message[len(prefix):])
    return message.replace('choose a smaller step_size,',
                           'choose more substeps, a smaller step_size,')


def failsafe_vector(model: Model, failsafe: Sequence[float] | None) -> NDArray[np.float64]:
    """
    Return the input vector before any sample: ``failsafe`` checked, or zeros if empty.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        Naming ``failsafe_inputs`` for a wrong length or a value out of its
        input's range.

    """
    inputs = tuple(model.input_names)
    failsafe = tuple(failsafe or ())
    if failsafe and len(failsafe) != len(inputs):
        raise ParameterError('failsafe_inputs', list(failsafe),
                             f'one value per input ({", ".join(inputs)}), or empty')
    for name, value in zip(inputs, failsafe):
        low, high = model.input_range(name)
        if not low <= value <= high:
            raise ParameterError('failsafe_inputs', list(failsafe),
                                 f"values within each input's range ({name}: "
                                 f'[{low:g}, {high:g}])')
    return np.array(failsafe if failsafe else [0.0] * len(inputs), dtype=float)


def check_names(model: Model) -> None:
    """Raise a ParameterError when a state, input or output name is a node topic."""
    for key, names in (('state_names', model.state_names), ('input_names', model.input_names),
                       ('output_names', model.output_names)):
        for name in names:
            if name in RESERVED_NAMES:
                raise ParameterError(key, list(names), 'names that are not topics of '
                                     f'the node itself ({", ".join(RESERVED_NAMES)})')


def setup_plant(plant: str, values: Mapping[str, Any],
                inputs: Callable[[Model], InputFunction] | None = None) -> PlantSetup:
    """
    Build and check the model, integrator, policy and failsafe inputs of a plant.

    Parameters
    ----------
    plant : str
        A name of :data:`dynsim_ros.models.MODELS`.
    values : mapping
        Validated values (:func:`dynsim_ros.settings.plant.validate`): the
        model's parameters (any other name is refused by the model) and the
        node settings ``integrator``,
        ``step_size``, ``substeps``, ``input_policy``, ``allow_unstable``
        and ``failsafe_inputs``; a node setting not given takes its default.
    inputs : callable, optional
        ``inputs(model)`` returns ``u(t)``, the known input of an open-loop
        run (called once the model is built; it makes the ``exact`` policy
        possible, and ``u(0)`` is the operating input); without it the
        operating input is the failsafe vector.

    Returns
    -------
    PlantSetup
        The checked objects and the stability report.

    Raises
    ------
    ValueError
        For a combination that cannot run: a ParameterError, IntegratorError,
        PolicyError or StabilityError whose message says why.

    """
    settings = {spec.name: values.get(spec.name, spec.default)
                for spec in node_parameters(plant, values)}
    model = make_model(plant, {k: v for k, v in values.items() if k not in DEFAULTS})
    u = None if inputs is None else inputs(model)
    check_names(model)
    failsafe = failsafe_vector(model, settings['failsafe_inputs'])
    integrator = make_integrator(settings['integrator'])
    policy = make_policy(settings['input_policy'], u)
    step_size = float(settings['step_size'])
    substeps = int(settings['substeps'])
    simulation = Simulation(model, integrator, policy, step_size, substeps=substeps)
    u0 = failsafe if u is None else np.asarray(u(0.0), dtype=float)
    try:
        with np.errstate(all='ignore'):
            report = check_step(model, integrator, simulation.inner_step,
                                allow_unstable=settings['allow_unstable'], u=u0)
            accuracy = plant_root_error(model, integrator, simulation.inner_step, u=u0)
    except StabilityError as err:
        raise StabilityError(inner_step_message(str(err), step_size, substeps)) from None
    return PlantSetup(plant, model, integrator, policy, simulation, step_size, report,
                      accuracy, failsafe, u0, u, substeps)


def open_loop_setup(plant: str, values: Mapping[str, Any],
                    functions: Mapping[str, Callable[[float], float]] | None = None) -> PlantSetup:
    """
    Return :func:`setup_plant` of an open-loop run with known input functions.

    Parameters
    ----------
    plant, values
        As for :func:`setup_plant`.
    functions : dict, optional
        Input name -> callable of time [s]; inputs not given are 0
        (:func:`dynsim_ros.numerics.open_loop.input_function`, which refuses
        an unknown name).

    """
    return setup_plant(plant, values, inputs=lambda model: input_function(model, functions))
