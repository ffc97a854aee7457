"""
Settings of the plant node besides the model's own parameters, ROS-free.

The plant node declares its ROS parameters from these specs; the scenario
reader, ``simulate`` and the loops import them, so each name, default and
bound is written here only.
"""

import dataclasses

from dynsim_ros.faults.actuator import ACTUATOR_FAULT_KEYS, actuator_parameters
from dynsim_ros.models import model_class
from dynsim_ros.numerics.integrators import INTEGRATORS
from dynsim_ros.numerics.policies import DEFAULT_POLICY, STREAM_POLICIES
from dynsim_ros.params.spec import Param, validate_all
from dynsim_ros.runtime import topics

#: Parameters of the node itself (the model's come first).
NODE_PARAMETERS = (
    Param('integrator', 'rk4', 'fixed-step integration method', kind='str',
          choices=tuple(INTEGRATORS)),
    Param('step_size', 0.01, 'frame period: the simulated step and the timer period',
          unit='s', minimum=1e-4, maximum=3600.0, read_only=True),
    Param('substeps', 1, 'integration steps per frame, each of step_size / substeps '
          '(the stability check uses that inner step)', kind='int', minimum=1,
          maximum=10_000, read_only=True),
    Param('input_policy', DEFAULT_POLICY, 'how the integrator stages get their inputs from the '
          'samples', kind='str', choices=tuple(STREAM_POLICIES)),
    Param('publish_every', 1, 'publish every k-th frame', kind='int', minimum=1,
          maximum=1_000_000),
    Param('input_timeout', 0.0, 'an input older than this takes its failsafe value '
          '(0 = never stale)', unit='s', minimum=0.0),
    Param('failsafe_inputs', (), 'value of each input when stale or before its first '
          'sample, one per input (empty = zeros)', kind='float_list'),
    Param('max_catch_up_frames', 10, 'most frames one late wake-up runs before the plant '
          'slips (real time)', kind='int', minimum=1, maximum=100_000),
    Param('allow_unstable', False, 'run even when the step size is unstable for the '
          'integrator on this plant', kind='bool'),
    Param('diagnostics_period', 1.0, 'wall-clock period of the diagnostics', unit='s',
          minimum=0.05, maximum=60.0, read_only=True),
)

#: Each node setting's spec, by name.
SPECS = {spec.name: spec for spec in NODE_PARAMETERS}

#: Each node setting's default, by name.
DEFAULTS = {spec.name: spec.default for spec in NODE_PARAMETERS}

#: Parameters every ROS node has (rclpy declares them); no model parameter may be one.
ROS_PARAMETERS = ('use_sim_time',)

#: Topic names a state, input or output may not have (the node's own topics).
RESERVED_NAMES = (topics.STATE, topics.DIAGNOSTICS.lstrip('/'), topics.CLOCK.lstrip('/'),
                  'rosout', 'parameter_events')


def executable(plant):
    """Return the console script that runs the plant node of ``plant``: ``<plant>_plant``."""
    return f'{plant}_plant'


def node_parameters(plant, values=None):
    """
    Return the node settings of ``plant``: ``NODE_PARAMETERS`` with the model's defaults.

    A model may prefer other defaults for the values given
    (:meth:`dynsim_ros.models.base.Model.setting_defaults`: a Co-Simulation
    FMU's integrator is ``fmu_cosimulation``).

    Raises
    ------
    ValueError
        For an unknown plant, or values the model's preference depends on
        that are not allowed (a ParameterError).

    """
    preferred = model_class(plant).setting_defaults(values)
    return tuple(dataclasses.replace(spec, default=preferred[spec.name])
                 if spec.name in preferred else spec for spec in NODE_PARAMETERS)


def model_parameters(plant, values=None):
    """
    Return the model's parameters for ``values`` (an ``fmu``'s depend on ``fmu_path``).

    Raises
    ------
    ValueError
        For an unknown plant, values the parameters depend on that are not
        allowed (a ParameterError, e.g. a bad FMU), or a model parameter with
        the name of a node setting.

    """
    specs = tuple(model_class(plant).parameter_specs(values))
    reserved = tuple(SPECS) + ROS_PARAMETERS
    for spec in specs:
        if spec.name in reserved:
            raise ValueError(f"the {plant} plant's parameter '{spec.name}' has the name of a "
                             f"node setting ({', '.join(reserved)}); rename it in the model")
    return specs


def all_parameters(plant, values=None):
    """
    Return every parameter the node of ``plant`` declares: the model's, then the node's.

    ``values`` are the values given so far; the ``fmu`` plant's parameters and
    defaults depend on its ``fmu_path`` among them.

    Raises
    ------
    ValueError
        See :func:`model_parameters` and :func:`node_parameters`.

    """
    return model_parameters(plant, values) + node_parameters(plant, values)


def model_values(plant, values):
    """Return those of ``values`` that are the model's own parameters."""
    names = {spec.name for spec in model_parameters(plant, values)}
    return {k: v for k, v in values.items() if k in names}


def fault_parameters(model):
    """
    Return the actuator fault parameters of every input of ``model`` (``<input>.fault``, ...).

    They depend on the model's input names, units and ranges, so the node
    declares them once its model is built.
    """
    return tuple(spec for name in model.input_names for spec in actuator_parameters(
        name, model.unit(name), *model.input_range(name)))


#: Names after ``<input>.`` of the actuator fault parameters.
FAULT_SUFFIXES = ('fault',) + tuple(f'fault_{k}' for k in ACTUATOR_FAULT_KEYS)


def is_fault_parameter(name):
    """Return whether ``name`` has the form of an actuator fault parameter, ``<input>.fault*``."""
    return '.' in name and name.split('.', 1)[1] in FAULT_SUFFIXES


def validate(plant, values):
    """
    Return the node's validated parameter values (defaults for those not given).

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For an unknown name or a value that is not allowed.

    """
    return validate_all(all_parameters(plant, values), values)
