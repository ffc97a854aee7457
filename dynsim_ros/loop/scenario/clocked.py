"""
How a scenario runs under the ``clock`` node, without ROS: parameters and time axes.

:func:`plan` turns a scenario, a clock (``wall``, ``paced``, ``lockstep``)
and a controller (``builtin``, ``external``) into a :class:`ClockPlan`: the
clock node's parameters, each of our nodes' extra parameters
(``use_sim_time`` and, in lockstep, the streams of their inputs), and the
stream of every recorded signal, so that :func:`lockstep_series` can give
each lockstep sample its instant by counting.  The design and why it is
exact: ``doc/clock.md``.
"""

from dataclasses import dataclass, field

from dynsim_ros.params.spec import as_lists
from dynsim_ros.runtime.clock import NS, Stream, to_ns
from dynsim_ros.runtime.diagnostics import CONTROLLER, PLANT, SENSOR, SIGNAL
from dynsim_ros.runtime.topics import delivered, MEASUREMENT, SETPOINT
from dynsim_ros.settings.trigger import event_triggered
import yaml

#: The clocks a loop runs under: the system clock, or the clock node.
CLOCKS = ('wall', 'paced', 'lockstep')

#: Who closes the loop: our controller node, or the user's.
CONTROLLERS = ('builtin', 'external')

#: Name of the clock node (and its executable).
CLOCK_NODE = 'clock'

#: Lockstep with our nodes only: how far the clock may run ahead of them, in periods of
#: the slowest of them (they count their inputs, so any lead gives the same numbers; a
#: bounded one keeps the clock near the loop).
LEAD_PERIODS = 4


@dataclass
class ClockPlan:
    """
    A scenario's run under one clock.

    Attributes
    ----------
    clock : str
        One of :data:`CLOCKS`.
    controller : str
        One of :data:`CONTROLLERS`.
    clock_params : dict
        Parameters of the clock node (empty for ``wall``): with the plants of
        the run (:func:`plants`) and the scenario's name, the entities of its
        standard simulation services.
    node_params : dict
        Extra parameters of each of our node roles.
    streams : dict
        Lockstep: the :class:`Stream` of each recorded Float64 signal
        (``setpoint``, ``measurement``, ``command``, ``disturbance``), by
        record key, in the scenario's namespace.
    external_after : tuple of str
        Lockstep with an external controller: the ``lockstep_after`` streams
        of a producer that feeds it (the runner's setpoint).

    """

    clock: str
    controller: str
    clock_params: dict = field(default_factory=dict)
    node_params: dict = field(default_factory=dict)
    streams: dict = field(default_factory=dict)
    external_after: tuple = ()

    @property
    def clocked(self):
        """Return whether the nodes follow the clock node (``use_sim_time``)."""
        return self.clock != 'wall'

    def params_yaml(self, scenario):
        """Return a ROS 2 parameters file (text) with the plan's node parameters."""
        blocks = {}
        for launch in scenario.nodes():
            values = self.node_params.get(launch.role)
            if values:
                blocks[scenario.fqn(launch.name)] = {'ros__parameters': as_lists(values)}
        return yaml.safe_dump(blocks, default_flow_style=False, sort_keys=True)

    def clock_yaml(self):
        """Return the clock node's parameters file (text)."""
        return yaml.safe_dump({f'/{CLOCK_NODE}': {'ros__parameters': as_lists(self.clock_params)}},
                              default_flow_style=False, sort_keys=True)


def _seconds(ns):
    """Return nanoseconds as seconds text for a stream."""
    return f'{ns / NS:.9g}'


def _spec(topic, period, offset=0):
    """Return ``TOPIC:PERIOD[:OFFSET]`` text."""
    return f'{topic}:{_seconds(period)}' + (f':{_seconds(offset)}' if offset else '')


def plants(scenario):
    """Return the clock's ``plants`` of a scenario: ``NODE:MODEL`` of its plant node."""
    return tuple(f'{scenario.fqn(launch.name)}:{scenario.plant}' for launch in scenario.nodes()
                 if launch.role == PLANT)


def plan(scenario, clock='wall', real_time_factor=1.0, controller='builtin',
         lockstep_timeout=2.0):
    """
    Return the :class:`ClockPlan` of a scenario.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The loaded scenario.
    clock : str
        ``wall`` (no clock node), ``paced`` or ``lockstep``.
    real_time_factor : float
        The paced clock's rate.
    controller : str
        ``builtin`` or ``external``: an external controller's first command
        is expected one controller period after the start (a ROS timer
        created before the first tick), then one per period.
    lockstep_timeout : float
        Wall seconds a lockstep tick waits before it reports a participant.

    Raises
    ------
    ValueError
        For an unknown clock or controller.

    """
    if clock not in CLOCKS:
        raise ValueError(f"clock '{clock}' is not allowed: one of {', '.join(CLOCKS)}")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller '{controller}' is not allowed: one of "
                         f"{', '.join(CONTROLLERS)}")
    result = ClockPlan(clock, controller)
    if clock == 'wall':
        return result
    frame = to_ns(scenario.publish_period)
    external = controller == 'external'
    # An event-triggered node acts at each sample of its input (doc/clock.md).
    sensor = frame if event_triggered(scenario.params[SENSOR]) else \
        to_ns(scenario.sample_time(SENSOR))
    control = sensor if not external and event_triggered(scenario.params[CONTROLLER]) \
        else to_ns(scenario.sample_time(CONTROLLER))
    command_offset = control if external else 0
    roles = {PLANT: {}, SENSOR: {}, CONTROLLER: {}}
    if scenario.disturbance_input:
        roles[SIGNAL] = {}
    for values in roles.values():
        values['use_sim_time'] = True
    result.node_params = roles
    result.clock_params = {'step_size': scenario.step_size, 'start_paused': True,
                           'real_time_factor': float(real_time_factor),
                           'plants': plants(scenario), 'scenario': scenario.name}
    if clock == 'paced':
        result.clock_params['mode'] = 'paced'
        return result
    ns = scenario.namespace
    dist = to_ns(scenario.sample_time(SIGNAL)) if scenario.disturbance_input else None
    plant_inputs = [_spec(scenario.command_input, control, command_offset)]
    if dist:
        plant_inputs.append(_spec(scenario.disturbance_input, dist))
    roles[PLANT].update(lockstep=True, lockstep_inputs=tuple(plant_inputs))
    roles[SENSOR].update(lockstep=True, lockstep_inputs=(_spec('input', frame),))
    roles[CONTROLLER].update(lockstep=True, lockstep_inputs=(_spec('measurement', sensor),))
    if dist:
        roles[SIGNAL].update(lockstep=True)
    # A producer that feeds the external controller counts by its deliveries.
    fed = delivered if external else str
    participants = [_spec(f'{ns}/state', frame), _spec(fed(f'{ns}/{MEASUREMENT}'), sensor),
                    _spec(f'{ns}/command', control, command_offset)]
    result.streams = {'measurement': Stream('measurement', sensor),
                      'command': Stream('command', control, command_offset),
                      'setpoint': Stream('setpoint', control)}
    if dist:
        participants.append(_spec(f'{ns}/{scenario.disturbance_input}', dist))
        result.streams['disturbance'] = Stream(scenario.disturbance_input, dist)
    if external:
        # The external node needs every sample made before its instant, delivered, and no
        # tick past its instant before its command: the deliveries (each after that
        # command) say both.  Our plant counts its inputs and need not hold a tick back
        # (the sensor's delivery at t waits for the frame before t: at most a frame behind).
        participants.remove(_spec(f'{ns}/state', frame))
        del roles[CONTROLLER]
        after = (_spec('command', control, command_offset),)
        roles[SENSOR]['lockstep_after'] = after
        result.external_after = after
        participants.append(_spec(delivered(f'{ns}/{SETPOINT}'), control))
    step = to_ns(scenario.step_size)
    slowest = max([frame, sensor, control] + ([dist] if dist else []))
    lead = 0 if external else LEAD_PERIODS * -(-slowest // step)
    result.clock_params.update(mode='lockstep', participants=tuple(participants),
                               lockstep_lead=lead, lockstep_timeout=float(lockstep_timeout))
    return result


def lockstep_series(pairs, stream):
    """
    Return ``(instant [s], value)`` of lockstep samples, each at its instant by count.

    ``pairs`` are ``(arrival, value)`` in arrival order (one writer, so in
    the order sent); NaN placeholders (a sample not delivered) are left out.
    """
    out = []
    for k, (_, value) in enumerate(pairs):
        if value == value:
            out.append((stream.instant(k) / NS, value))
    return out


def hop_times(wall, plan, scenario):
    """
    Return the mean wall time [s] of each hop of a lockstep loop.

    ``wall`` has the publication times (source timestamps, as the monitor
    received them) of every ``clock`` tick and of the ``state``,
    ``measurement`` and ``command`` messages, in order; a
    message of instant ``t`` is matched with the tick of ``t`` (``tick ->``
    entries: with a lead the clock runs ahead, so these include the lead) and
    with the message it waited for: the plant frame a measurement samples
    (the frame before it), the measurement a command uses (the last one
    before it) and the first frame that waits for a command under the
    default input policy (the frame after its instant: a frame goes out once
    the commands made before it are in).  These three hops are the loop's
    chain; ``tick -> next tick`` is the wall time per tick.
    """
    ticks = wall.get('clock', [])
    step = to_ns(scenario.step_size)
    frame = Stream('state', to_ns(scenario.publish_period))
    meas, cmd = plan.streams['measurement'], plan.streams['command']
    arrivals = {key: wall.get(key, []) for key in ('state', 'measurement', 'command')}
    streams = {'plant frame': ('state', frame), 'measurement': ('measurement', meas),
               'command': ('command', cmd)}
    out = {}
    for label, (key, stream) in streams.items():
        delays = []
        for k, arrival in enumerate(arrivals[key]):
            tick = stream.instant(k) // step
            if tick < len(ticks):
                delays.append(arrival - ticks[tick])
        if delays:
            out[f'tick -> {label}'] = sum(delays) / len(delays)
    # (label, later message, its stream, earlier message, index of the one it waited for)
    chain = [('plant frame -> measurement', 'measurement', meas, 'state',
              lambda t: frame.before(t) - 1),
             ('measurement -> command', 'command', cmd, 'measurement',
              lambda t: meas.before(t) - 1),
             ('command -> next plant frame', 'state', frame, 'command',
              lambda t: cmd.due(t - frame.period) - 1
              if t >= frame.period and cmd.is_due(t - frame.period) else -1)]
    for label, key, stream, earlier, index in chain:
        delays = []
        for k, arrival in enumerate(arrivals[key]):
            j = index(stream.instant(k))
            if 0 <= j < len(arrivals[earlier]):
                delays.append(arrival - arrivals[earlier][j])
        if delays:
            out[label] = sum(delays) / len(delays)
    if len(ticks) > 1:
        out['tick -> next tick'] = (ticks[-1] - ticks[0]) / (len(ticks) - 1)
    return out
