"""
The diagnostics contract of every dynsim_ros node, without ROS.

Each node publishes one status on ``/diagnostics`` named
``<node fully qualified name>: <role>`` (:func:`status_name`); its values
are text (:func:`text`) under the keys listed here, snake_case.  The nodes
publish through :mod:`dynsim_ros.nodes.diagnostics`; the loop monitor finds
statuses and reads values (:func:`number`, :func:`flag`) with the same
names.  The pages in ``doc/`` describe every key and its unit.
"""

import math

#: Levels, as in diagnostic_msgs/msg/DiagnosticStatus.
OK, WARN, ERROR = 0, 1, 2

#: Roles, the suffix of a status name.
PLANT, SENSOR, CONTROLLER, SIGNAL, CLOCK = 'plant', 'sensor', 'controller', 'signal', 'clock'
ROLES = (PLANT, SENSOR, CONTROLLER, SIGNAL, CLOCK)

#: Wall-clock period of the sensor's, controller's and signal's statuses [s].
STATUS_PERIOD = 1.0

#: The text of a value that is not known (yet).
NOT_AVAILABLE = 'n/a'


def status_name(fqn, role):
    """
    Return the status name of the node ``fqn`` in ``role``.

    Raises
    ------
    ValueError
        When ``role`` is not one of :data:`ROLES`.

    """
    if role not in ROLES:
        raise ValueError(f"diagnostics role {role!r}: one of {', '.join(ROLES)}")
    return f'{fqn}: {role}'


class PlantKeys:
    """Keys of the plant node's status (``INPUT_*`` are prefixes, see :func:`input_key`)."""

    PLANT = 'plant'
    MODE = 'mode'
    SIMULATED_TIME = 'simulated_time'
    INTEGRATOR = 'integrator'
    INPUT_POLICY = 'input_policy'
    STEP_SIZE = 'step_size'
    MAX_STABLE_STEP = 'max_stable_step'
    STABILITY_MARGIN = 'stability_margin'
    ROOT_ERROR = 'root_error'
    FRAMES_RUN = 'frames_run'
    LATE_CALLBACKS = 'late_callbacks'
    CATCH_UP_FRAMES = 'catch_up_frames'
    SLIPS = 'slips'
    SLIPPED_FRAMES = 'slipped_frames'
    CLOCK_JUMPS_BACK = 'clock_jumps_back'
    LATENESS_P50 = 'lateness_p50'
    LATENESS_P99 = 'lateness_p99'
    LATENESS_MAX = 'lateness_max'
    COMPUTE_MEAN = 'compute_mean'
    COMPUTE_MAX = 'compute_max'
    REAL_TIME_FACTOR = 'real_time_factor'
    INPUT_AGE = 'input_age'
    INPUT_STALE = 'input_stale'
    INPUT_REJECTED = 'input_rejected'
    INPUT_ACCEPTED = 'input_accepted'
    ACTUATOR_FAULT = 'actuator_fault'
    MODEL_HEALTH = 'model_health'
    FAULT = 'fault'


class SensorKeys:
    """Keys of the sensor node's status."""

    PUBLISH_RATE = 'publish_rate'
    EXPECTED_RATE = 'expected_rate'
    INPUT_AGE = 'input_age'
    STALE = 'stale'
    STALE_TIMEOUT = 'stale_timeout'
    INPUTS_RECEIVED = 'inputs_received'
    SAMPLES = 'samples'
    PUBLISHED = 'published'
    DROPPED = 'dropped'
    REJECTED = 'rejected'
    FAULT = 'fault'
    SUPPRESSED = 'suppressed'
    EVENT_INTERVAL = 'event_interval'
    INTERVAL_MISMATCH = 'interval_mismatch'


class ControllerKeys:
    """Keys of the controller node's status."""

    TYPE = 'type'
    SAMPLE_TIME = 'sample_time'
    COMMAND_RATE = 'command_rate'
    COMMANDS_PUBLISHED = 'commands_published'
    COMMAND = 'command'
    SETPOINT = 'setpoint'
    SETPOINT_SOURCE = 'setpoint_source'
    MEASUREMENT_AGE = 'measurement_age'
    MEASUREMENT_TIMEOUT = 'measurement_timeout'
    STALE = 'stale'
    STALE_ACTION = 'stale_action'
    ACTION = 'action'
    SATURATED_COMMANDS = 'saturated_commands'
    REJECTED_MEASUREMENTS = 'rejected_measurements'
    REJECTED_SETPOINTS = 'rejected_setpoints'
    EVENT_INTERVAL = 'event_interval'
    INTERVAL_MISMATCH = 'interval_mismatch'


class SignalKeys:
    """Keys of the signal node's status."""

    PROFILE = 'profile'
    SAMPLE_TIME = 'sample_time'
    VALUE = 'value'
    PUBLISHED = 'published'


class ClockKeys:
    """Keys of the clock node's status (``LOCKSTEP_*`` and ``MESSAGES`` are prefixes)."""

    MODE = 'mode'
    STATE = 'state'
    SIMULATED_TIME = 'simulated_time'
    TICKS_PUBLISHED = 'ticks_published'
    REAL_TIME_FACTOR = 'real_time_factor'
    REAL_TIME_FACTOR_ACHIEVED = 'real_time_factor_achieved'
    CATCH_UP_SLIPS = 'catch_up_slips'
    LOCKSTEP_WAITS = 'lockstep_waits'
    LOCKSTEP_TIMEOUTS = 'lockstep_timeouts'
    MESSAGES = 'messages'


def input_key(prefix, input_name):
    """Return the plant key ``<prefix>.<input>`` (e.g. ``input_age.inflow``)."""
    return f'{prefix}.{input_name}'


def text(value):
    """
    Return a diagnostics value as text.

    Floats get up to 6 significant digits (``inf`` for an infinite one),
    booleans ``true``/``false``, None ``n/a``; anything else ``str()``.
    """
    if value is None:
        return NOT_AVAILABLE
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return 'inf' if math.isinf(value) else f'{value:.6g}'
    return str(value)


def number(values, key):
    """Return the value of ``key`` in a status's ``values`` as a finite float, or None."""
    try:
        value = float(values.get(key, NOT_AVAILABLE))
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def flag(values, key):
    """Return whether ``key`` in a status's ``values`` is ``true``."""
    return values.get(key) == text(True)
