"""
The closed loop of a scenario without ROS, as fast as it can run.

The nodes' own cores (:mod:`dynsim_ros.cores`: the plant node's
:class:`~dynsim_ros.cores.plant.PlantCore` and the sensor, controller and
signal cores, which hold those nodes' whole behaviour) are stepped on the
plant's frame grid ``t_n = n h``.  The sensor samples every ``sensor.sample_time``, the
controller updates every ``controller.sample_time`` and the signal node
publishes every ``signal.sample_time`` (all whole multiples of ``h``), at
frame starts.  The plant output exists only at the frames the plant
publishes (every ``publish_every``-th), as online.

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
failsafe value at its ticks, as its node does.  An event-triggered node's
interval between inputs is checked against its ``sample_time`` by its core
(:mod:`dynsim_ros.runtime.event_interval`); a mismatch is
one of the trace's ``extra['warnings']`` (a ``WARNING`` line of the report).

The online loop lies between the two, plus message latencies (well under a
millisecond on one host) and jitter.  Everything starts together at
``t = 0`` (online the nodes start one after another, but the loop is at
rest until the step, so this changes nothing).

The controller node's behaviour is its core's: before the first measurement
it commands ``failsafe_command``, a measurement older than
``measurement_timeout`` is stale (``stale_action``).  The plant is its node's
core, driven one frame at a time (:meth:`~dynsim_ros.cores.plant.PlantCore.step`)
with each sample offered at the time it is in force: a sample outside the
input's range is ignored (the previous one stays), an input without a sample
or older than ``input_timeout`` takes its failsafe value, the plant publishes
every ``publish_every``-th frame, and a frame whose result is not finite puts
the plant in its fault state (it publishes no more; the trace's
``extra['warnings']`` says why), exactly as the plant node does.

Faults: the plant's actuator faults (its ``<input>.fault*`` parameters) act
on the inputs each frame in the plant core, and the sensor's in the sensor
core.  A scheduled fault (:mod:`dynsim_ros.loop.scenario.fault_schedule`)
takes effect at the first frame at or after its time: its parameters are
set on the plant's actuators or the sensor model then, which online is the
frame whose step the runner's parameter set reaches first.
"""

import math

from dynsim_ros.cores.controller import ControllerCore
from dynsim_ros.cores.plant import PlantCore
from dynsim_ros.cores.sensor import SensorCore
from dynsim_ros.cores.signal_source import SignalCore
from dynsim_ros.faults.actuator import ActuatorFaults
from dynsim_ros.loop.judging.traces import Series, Trace
from dynsim_ros.metrics import peak_abs
from dynsim_ros.params.spec import validate_all
from dynsim_ros.runtime.diagnostics import PLANT
from dynsim_ros.settings import plant as plant_settings
from dynsim_ros.settings.plant_setup import setup_plant
import numpy as np

#: Transport models of the offline loop.
TRANSPORTS = ('sample', 'none')
#: A time within this many periods of a whole number of periods is at it.
PERIOD_TOLERANCE = 1e-9


def _first_frame(t, period):
    """Return the index of the first instant ``k * period`` at or after ``t`` [s]."""
    return int(math.ceil(t / period - PERIOD_TOLERANCE))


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
    """Return the scenario's :class:`ControllerCore` (the controller node's behaviour)."""
    return ControllerCore(scenario.params['controller'])


def build_signal(scenario):
    """Return the signal node's :class:`SignalCore`, or None without a disturbance input."""
    if not scenario.disturbance_input:
        return None
    return SignalCore(scenario.params['signal'])


def build_sensor(scenario):
    """Return the scenario's :class:`SensorCore` (the sensor node's behaviour)."""
    return SensorCore(scenario.params['sensor'])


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
    build_signal(scenario)
    return setup


def build_actuators(scenario, model):
    """
    Return the plant's :class:`ActuatorFaults` and its fault parameter values.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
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
            n = _first_frame(t_step + after, h)
            events.setdefault(n, []).append((fault.node, params))
    return events


class _Nodes:
    """
    The sensor, controller and signal of the offline loop: their cores on the frame grid.

    Each frame, :meth:`disturbance` is the signal node's value if it publishes
    then, and :meth:`sense_and_control` the sensor's sample and the
    controller's command, both decided by the nodes' cores
    (:mod:`dynsim_ros.cores`); only the transport is the offline loop's.
    """

    def __init__(self, scenario, delayed, controller_on):
        self.sensor = build_sensor(scenario)
        self.controller = build_controller(scenario)
        self.signal = build_signal(scenario)
        self.h = scenario.step_size
        self.delayed = delayed
        self.controller_on = controller_on
        self.setpoint, self.measurement, self.command, self.disturbances = [], [], [], []

    def step_time(self, step):
        """Return when the step happens: the first controller (signal) tick at or after it."""
        k = (self.controller if self.signal is None else self.signal).cadence.frames(self.h)
        return _first_frame(step.time, k * self.h) * k * self.h

    def disturbance(self, n, t):
        """Return the signal published at frame ``n`` (time ``t``), or None."""
        if self.signal is None or not self.signal.cadence.due(n, self.h):
            return None
        d = self.signal.at(t)
        self.disturbances.append((t, d))
        return d

    def _sense(self, n, t_ns, published, latest, previous):
        """Return the sensor's measurement at frame ``n`` (None: none)."""
        sensor = self.sensor
        if sensor.event:                # each published plant frame as it arrives
            return sensor.sample_at(latest, t_ns) if published else None
        if not sensor.cadence.due(n, self.h):
            return None
        return sensor.sample_at(previous if self.delayed and previous is not None
                                else latest, t_ns)

    def sense_and_control(self, n, t, t_ns, published, latest, previous):
        """
        Return the controller's command at frame ``n`` (None: none).

        ``published`` says whether the plant published frame ``n``;
        ``latest`` and ``previous`` are its last two published outputs.
        """
        fresh = self._sense(n, t_ns, published, latest, previous)
        ctrl = self.controller
        # Under 'sample' a timer-triggered controller uses the measurement from its next tick.
        later = fresh is not None and self.delayed and not ctrl.event
        if fresh is not None:
            self.measurement.append((t, fresh))
        if ctrl.event:
            due = ctrl.event_computes(fresh is not None and ctrl.arrived(fresh, t_ns),
                                      ctrl.cadence.due(n, self.h))
        else:
            if fresh is not None and not later:
                ctrl.measure(fresh, t_ns)
            due = ctrl.cadence.due(n, self.h)
        command = None
        if due:
            if self.controller_on:
                command = ctrl.sample(t, ctrl.age(t_ns))
                self.command.append((t, command))
            self.setpoint.append((t, ctrl.setpoint_at(t)))
        if later:
            ctrl.measure(fresh, t_ns)
        return command

    def _note(self, transport):
        """Return the trace's note: the transport and the event triggers."""
        return (f"offline, transport '{transport}': " + (
            'one sample of delay on each hop (plant->sensor, sensor->controller, '
            'controller->plant), the online worst case' if self.delayed else
            'no delay between the nodes, the online best case')) + ''.join(
            f'; {role} triggered by each {what} (no sample of delay before it)'
            for role, what, on in (('sensor', 'plant frame', self.sensor.event),
                                   ('controller', 'measurement', self.controller.event))
            if on)

    def trace(self, output, transport, t_step, plant_errors=()):
        """Return the run's :class:`Trace` with the plant's ``output`` records."""
        warnings = [f'the {role}: {core.interval_problem()}'
                    for role, core in (('sensor', self.sensor), ('controller', self.controller))
                    if core.interval_problem()] + [f'the plant: {text}' for text in plant_errors]
        return Trace(mode='offline', output=Series.of(output),
                     setpoint=Series.of(self.setpoint),
                     measurement=Series.of(self.measurement), command=Series.of(self.command),
                     disturbance=Series.of(self.disturbances) if self.signal else None,
                     note=self._note(transport),
                     extra={'transport': transport, 'step_time': t_step,
                            'warnings': warnings})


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
    errors = []                             # the plant core's errors (its fault)
    plant, fault_values = build_plant(
        scenario, lambda level, text, kind=None: errors.append(text) if level == 'error' else None)
    nodes = _Nodes(scenario, delayed, controller_on)
    h = scenario.step_size
    t_step = nodes.step_time(scenario.step)
    frames = _first_frame(t_step + duration, h) + 1
    events = _events(scenario, t_step, h)
    # A sample made at frame n's start is in force from then (none), or just after (sample).
    lag = 1 if delayed else 0
    latest_published = previous = None      # the last two published controlled outputs
    out = []
    with np.errstate(all='ignore'):
        for n in range(frames):
            t, t_ns = n * h, n * plant.period
            for node, params in events.get(n, ()):
                if node == PLANT:
                    plant.advance_to(n)     # the step into frame n: before the fault
                    fault_values.update(params)
                    plant.configure_faults(fault_values, t_ns)
                else:
                    nodes.sensor.change(params, t)
            # The plant publishes frame n with the inputs in force at its start.
            published = plant.step(t_ns, ahead=False)
            if published:
                y = published[0].values[scenario.controlled_output]
                out.append((t, y))
                previous, latest_published = latest_published, y
            d = nodes.disturbance(n, t)
            if d is not None:
                plant.offer(scenario.disturbance_input, d, t_ns + lag, ordered=False)
            command = nodes.sense_and_control(n, t, t_ns, bool(published), latest_published,
                                              previous)
            if command is not None:
                plant.offer(scenario.command_input, command, t_ns + lag, ordered=False)
    return nodes.trace(out, transport, t_step, errors)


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
