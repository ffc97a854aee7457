"""
The closed loop of a scenario without ROS, as fast as it can run.

The same core objects as the nodes (the plant node's own
:class:`dynsim_ros.cores.plant.PlantCore`, a
:class:`dynsim_ros.sensors.SensorModel`, the controller object, the same
signal profiles) are stepped on the plant's frame grid ``t_n = n h``.  The
sensor samples every ``sensor.sample_time``, the controller updates every
``controller.sample_time`` and the signal node publishes every
``signal.sample_time`` (all whole multiples of ``h``), at frame starts.  The
plant output exists only at the frames the plant publishes (every
``publish_every``-th), as online.

Transport between the nodes (``transport``):

- ``sample`` (default): one sample of delay on every hop where the online
  loop has one, its worst case.  Online, each hop is a message that waits
  for the next tick of its receiver: the sensor reads the plant output
  published at the latest frame (up to one frame old), the controller the
  latest measurement (up to one controller period old), and a plant frame
  uses the latest command and disturbance that had arrived by its start (up
  to one frame old).  Offline with ``sample`` the sensor at frame ``n`` reads
  the output of frame ``n - 1``, the controller the measurement of its
  previous tick, and frame ``n`` uses the command and disturbance made at
  frame ``n - 1``.
- ``none``: no delay: at frame ``n`` the sensor reads frame ``n``'s output,
  the controller uses that measurement at once and the plant uses that
  command in frame ``n`` (the online loop's best case).

Triggers (the sensor's and the controller's ``trigger``): with ``event`` the
sensor measures each published plant frame as it arrives and the
controller computes on each measurement as it arrives, so those hops have
no sample of delay under either transport; the command still reaches the
plant frame after the one it was computed from (the plant computes each
frame ahead, from the samples in force at its start), under ``sample``.
Before the first measurement an event-triggered controller commands its
failsafe value at its ticks, as its node's timer does.  An event-triggered
node's interval between inputs is checked against its ``sample_time`` as
the nodes check it (:mod:`dynsim_ros.runtime.event_interval`); a mismatch is
one of the trace's ``extra['warnings']`` (a ``WARNING`` line of the report).

The online loop lies between the two, plus message latencies (well under a
millisecond on one host) and jitter.  Everything starts together at
``t = 0`` (online the nodes start one after another, but the loop is at
rest until the step, so this changes nothing).

The controller node's behaviour is kept: before the first measurement it
commands ``failsafe_command``.  The plant is its node's core, driven one
frame at a time (:meth:`~dynsim_ros.cores.plant.PlantCore.step`) with each
sample offered at the time it is in force: a sample outside the input's
range is ignored (the previous one stays), an input without a sample or
older than ``input_timeout`` takes its failsafe value, the plant publishes
every ``publish_every``-th frame, and a frame whose result is not finite
puts the plant in its fault state (it publishes no more; the trace's
``extra['warnings']`` says why), exactly as the plant node does.

Faults: the plant's actuator faults (its ``<input>.fault*`` parameters) act
on the inputs each frame in the plant core, and the sensor's as in the
sensor node.  A scheduled fault (:mod:`dynsim_ros.loop.fault_schedule`)
takes effect at the first frame at or after its time: its parameters are
set on the plant's actuators or the sensor model then, which online is the
frame whose step the runner's parameter set reaches first.
"""

import math

from dynsim_ros.control import controller_class
from dynsim_ros.cores.plant import PlantCore
from dynsim_ros.faults.actuator import ActuatorFaults
from dynsim_ros.loop.traces import Series, Trace
from dynsim_ros.metrics import peak_abs
from dynsim_ros.numerics.signals import Signal
from dynsim_ros.runtime.event_interval import EventIntervals
from dynsim_ros.sensors.sensor_model import SensorModel
from dynsim_ros.settings import controller as controller_settings
from dynsim_ros.settings import plant as plant_settings, signal_source
from dynsim_ros.settings.params import validate_all
from dynsim_ros.settings.plant_setup import setup_plant
from dynsim_ros.settings.trigger import event_triggered
import numpy as np

#: Transport models of the offline loop.
TRANSPORTS = ('sample', 'none')


def plant_setup(scenario):
    """
    Return the scenario's :class:`~dynsim_ros.settings.plant_setup.PlantSetup`.

    The plant node's recipe on the plant block's values, so a combination
    the node would refuse is refused here with the same message.

    Raises
    ------
    ValueError
        For parameters the plant node would refuse (a bad value or failsafe
        input, an integrator or policy that cannot serve, an unstable step).

    """
    return setup_plant(scenario.plant, _plant_values(scenario))


def _plant_values(scenario):
    """Return the plant node's validated values of the scenario (no fault parameters)."""
    values = {k: v for k, v in scenario.params['plant'].items()
              if not k.startswith('qos_overrides.') and not plant_settings.is_fault_parameter(k)}
    return plant_settings.validate(scenario.plant, values)


def build_plant(scenario, log=None):
    """
    Return the scenario's :class:`PlantCore`, as its node builds it, and its fault values.

    The actuator faults of the plant block are in force from ``t = 0``;
    ``log`` is the core's (see :class:`PlantCore`).

    Raises
    ------
    ValueError
        For parameters the plant node would refuse.

    """
    values = _plant_values(scenario)
    core = PlantCore(setup_plant(scenario.plant, values), values, log)
    _, fault_values = build_actuators(scenario, core.simulation.model)
    core.configure_faults(fault_values, 0)
    return core, fault_values


def build_controller(scenario):
    """Return the scenario's controller object (its own parameters only)."""
    values = scenario.params['controller']
    cls = controller_class(values.get('type', controller_settings.TYPE_PARAMETER.default))
    names = {p.name for p in cls.parameters}
    return cls(**{k: v for k, v in values.items() if k in names})


def disturbance(scenario):
    """Return the signal node's profile as a Signal, or None without a disturbance input."""
    if not scenario.disturbance_input:
        return None
    return Signal(scenario.params['signal'].get('profile', signal_source.DEFAULTS['profile']))


def build_sensor(scenario):
    """Return the scenario's :class:`SensorModel` (its own parameters only)."""
    names = {p.name for p in SensorModel.parameters}
    return SensorModel(**{k: v for k, v in scenario.params['sensor'].items() if k in names})


def check(scenario):
    """
    Build every core object of the scenario once, as its nodes will at start.

    Returns
    -------
    dynsim_ros.settings.plant_setup.PlantSetup
        The plant's setup (its stability and root-error reports).

    Raises
    ------
    ValueError
        For a value or combination a node would refuse (the message names
        the parameter), so that no node needs to be started to find out.

    """
    setup = plant_setup(scenario)
    build_actuators(scenario, setup.model)
    build_sensor(scenario)
    build_controller(scenario)
    disturbance(scenario)
    return setup


def _ratio(scenario, role):
    """Return a node's sample time in plant frames."""
    return max(1, round(scenario.sample_time(role) / scenario.step_size))


def build_actuators(scenario, model):
    """
    Return the plant's :class:`ActuatorFaults` and its fault parameter values.

    Raises
    ------
    dynsim_ros.settings.params.ParameterError
        For a fault parameter of an input the plant does not have, or a bad value.

    """
    names = tuple(model.input_names)
    specs = {s.name: s for s in plant_settings.fault_parameters(model)}
    given = {k: v for k, v in scenario.params['plant'].items()
             if plant_settings.is_fault_parameter(k)}
    values = validate_all(specs.values(), given)
    actuators = ActuatorFaults(names)
    actuators.check(values)
    actuators.configure(values, 0.0)
    return actuators, values


def _events(scenario, t_step, h):
    """Return ``{frame: [(node, parameters), ...]}`` of the scheduled faults."""
    events = {}
    for fault in scenario.faults:
        times = [(fault.start, fault.parameters)]
        if fault.end is not None:
            times.append((fault.end, fault.cleared))
        for after, params in times:
            n = int(math.ceil((t_step + after) / h - 1e-9))
            events.setdefault(n, []).append((fault.node, params))
    return events


def run(scenario, transport='sample', duration=None, controller_on=True):
    """
    Run the scenario's loop offline and return its :class:`Trace`.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The loaded scenario.
    transport : str
        ``sample`` or ``none`` (see the module docstring).
    duration : float, optional
        Seconds after the step (default: the scenario's).
    controller_on : bool
        With False the command input stays at its failsafe value (a passive
        plant), for the reference of a disturbance scenario.

    Raises
    ------
    ValueError
        For an unknown transport or parameters the nodes would refuse.

    """
    if transport not in TRANSPORTS:
        raise ValueError(f"unknown transport '{transport}'; use one of {', '.join(TRANSPORTS)}")
    delayed = transport == 'sample'
    duration = scenario.duration if duration is None else float(duration)
    step = scenario.step
    errors = []                             # the plant core's errors (its fault)
    plant, fault_values = build_plant(
        scenario, lambda level, text, kind=None: errors.append(text) if level == 'error' else None)
    sensor = build_sensor(scenario)
    controller = build_controller(scenario)
    setpoint = scenario.setpoint_signal
    signal = disturbance(scenario)
    h = scenario.step_size
    k_sensor, k_control = _ratio(scenario, 'sensor'), _ratio(scenario, 'controller')
    k_signal = _ratio(scenario, 'signal') if signal is not None else 1
    # The step happens at the first controller (signal) tick at or after its time.
    k_step = k_signal if signal is not None else k_control
    t_step = math.ceil(step.time / (k_step * h) - 1e-9) * k_step * h
    frames = int(math.ceil((t_step + duration) / h - 1e-9)) + 1
    failsafe_command = float(scenario.params['controller'].get('failsafe_command', 0.0))
    sensor_event = event_triggered(scenario.params['sensor'])
    control_event = event_triggered(scenario.params['controller'])
    # The nodes' check of an event trigger's input interval against sample_time.
    intervals = {role: EventIntervals(scenario.sample_time(role), role)
                 for role, on in (('sensor', sensor_event), ('controller', control_event))
                 if on}

    events = _events(scenario, t_step, h)
    # A sample made at frame n's start is in force from then (none), or just after (sample).
    lag = 1 if delayed else 0
    measurement = None                      # the latest measurement the controller has
    latest_published = previous = None      # the last two published controlled outputs
    out, sp_rec, meas_rec, cmd_rec, dist_rec = [], [], [], [], []

    with np.errstate(all='ignore'):
        for n in range(frames):
            t = n * h
            t_ns = n * plant.period
            for node, params in events.get(n, ()):
                if node == 'plant':
                    fault_values.update(params)
                    plant.configure_faults(fault_values, t_ns)
                else:
                    sensor.update(**params)
            # The plant publishes frame n with the inputs in force at its start.
            published = plant.step(t_ns, ahead=False)
            if published:
                y = published[0].values[scenario.controlled_output]
                out.append((t, y))
                previous, latest_published = latest_published, y
            if signal is not None and n % k_signal == 0:
                d = float(signal(t))
                dist_rec.append((t, d))
                plant.offer(scenario.disturbance_input, d, t_ns + lag, ordered=False)
            fresh = None
            if sensor_event:
                if published:
                    intervals['sensor'].add(t_ns)
                    fresh = sensor.sample(latest_published)
            elif n % k_sensor == 0:
                fresh = sensor.sample(previous if delayed and previous is not None
                                      else latest_published)
            if fresh is not None:
                meas_rec.append((t, fresh))
                if control_event:
                    intervals['controller'].add(t_ns)
            if (fresh is not None or (measurement is None and n % k_control == 0)
                    if control_event else n % k_control == 0):
                r = float(setpoint(t))
                sp_rec.append((t, r))
                used = fresh if control_event else (
                    measurement if delayed or fresh is None else fresh)
                if controller_on:
                    command = failsafe_command if used is None else \
                        controller.update(r, used)
                    cmd_rec.append((t, command))
                    plant.offer(scenario.command_input, command, t_ns + lag, ordered=False)
            if fresh is not None:
                measurement = fresh
    note = (f"offline, transport '{transport}': " + (
        'one sample of delay on each hop (plant->sensor, sensor->controller, '
        'controller->plant), the online worst case' if delayed else
        'no delay between the nodes, the online best case')) + ''.join(
        f'; {role} triggered by each {what} (no sample of delay before it)'
        for role, what, on in (('sensor', 'plant frame', sensor_event),
                               ('controller', 'measurement', control_event)) if on)
    warnings = [f'the {role}: {check.message()}' for role, check in intervals.items()
                if check.mismatch] + [f'the plant: {text}' for text in errors]
    return Trace(mode='offline', output=Series.of(out), setpoint=Series.of(sp_rec),
                 measurement=Series.of(meas_rec), command=Series.of(cmd_rec),
                 disturbance=Series.of(dist_rec) if signal is not None else None,
                 note=note, extra={'transport': transport, 'step_time': t_step,
                                   'warnings': warnings})


def passive_peak(scenario, duration=None):
    """
    Return ``(peak, peak_time)`` of ``|controlled output|`` with the controller off.

    The plant runs offline with its command input at the failsafe value and
    the scenario's disturbance; the peak is taken over the judged window
    after the step (time from the step) [units of the output, s].
    """
    trace = run(scenario, transport='none', duration=duration, controller_on=False)
    t0 = trace.step_time(scenario.step)
    window = trace.output.between(t0, t0 + (scenario.duration if duration is None
                                            else duration))
    return peak_abs(window.t - t0, window.v)
