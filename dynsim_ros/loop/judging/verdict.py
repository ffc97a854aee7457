"""
The verdict of a finished online run, from the monitor's records, without ROS.

:func:`judge` turns the records of :class:`dynsim_ros.loop.online.monitor.LoopRecords`
(live, or read back from a bag by :mod:`dynsim_ros.loop.online.replay`) into the
run's :class:`~dynsim_ros.loop.judging.traces.Trace` and
:class:`~dynsim_ros.loop.judging.health.Health`.
"""

from dynsim_ros.loop.judging.health import assess, input_fed
from dynsim_ros.loop.judging.traces import Series, Trace
from dynsim_ros.loop.scenario import clocked
from dynsim_ros.runtime.clock import to_ns
from dynsim_ros.runtime.diagnostics import CONTROLLER
from dynsim_ros.settings import plant as plant_settings
import numpy as np

#: The plant's default diagnostics period [s].
DIAGNOSTICS_PERIOD = plant_settings.DEFAULTS['diagnostics_period']
#: Delivery time allowed to a diagnostics message on one host [s].
DELIVERY_SLACK = 0.05


def diagnostics_period(scenario):
    """Return the plant's diagnostics period [s]."""
    return float(scenario.plant_setting('diagnostics_period') or DIAGNOSTICS_PERIOD)


def judge(scenario, records, t_step, codes, logdir=None, plan=None, wall=None):
    """
    Return ``(trace, health)`` of a finished run from the monitor's records.

    The same for a live run and for one read back from a bag
    (:mod:`dynsim_ros.loop.online.replay`).

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario.
    records : dict
        :attr:`dynsim_ros.loop.online.monitor.LoopRecords.records`.
    t_step : float
        When the step arrived [s on the records' axis].
    codes : dict or None
        Each node's exit status after SIGINT (None: not known).
    logdir : str, optional
        The node logs, named among the problems of an unhealthy run.
    plan : dynsim_ros.loop.scenario.clocked.ClockPlan, optional
        The run's clock (default: wall); lockstep signals get their
        producers' instants and the step its instant.
    wall : dict, optional
        The monitor's wall arrivals (lockstep hops).

    """
    plan = plan or clocked.plan(scenario)
    period = diagnostics_period(scenario)
    problems = []
    inputs = [scenario.command_input] + ([scenario.disturbance_input]
                                         if scenario.disturbance_input else [])
    for name in inputs:
        # Under a clock the plant starts with the clock: its inputs come after.
        if not plan.clocked and not input_fed(records['diagnostics'], name,
                                              before=t_step + period + DELIVERY_SLACK):
            problems.append(f"the plant's diagnostics did not show input '{name}' "
                            'received by the step (plus one diagnostics period)')
    trace = _trace(scenario, records, plan, wall)
    if plan.clock == 'lockstep':
        t_step = trace.step_time(scenario.step)
    health = assess(records, trace, t_step, scenario.duration, scenario.publish_period,
                    scenario.sample_time(CONTROLLER), DIAGNOSTICS_PERIOD)
    health.clock = plan.clock
    health.exit_codes = dict(codes or {})
    health.problems = problems + health.problems
    for name, status in (codes or {}).items():
        if status != 0:
            health.problems.append(
                f'node {name} exited with status {status} after SIGINT (expected 0)'
                if status is not None else f'node {name} did not exit after SIGINT (killed; '
                'where it was is at the end of its log)')
    if not health.healthy and logdir:
        health.problems.append(f'node logs: {logdir}')
    return trace, health


def fault_events(scenario, t_step):
    """Return ``(time [s, monitor clock], fault, parameters)`` of the schedule, in order."""
    events = []
    for fault in scenario.faults:
        events.append((t_step + fault.start, fault, fault.parameters))
        if fault.end is not None:
            events.append((t_step + fault.end, fault, fault.cleared))
    return sorted(events, key=lambda event: event[0])


def _trace(scenario, records, plan, wall=None):
    """Return the run's :class:`Trace` from the monitor's records."""
    model_states = scenario.plant_model().state_names
    lockstep = plan.clock == 'lockstep'
    signals = {key: records[key] for key in ('setpoint', 'measurement', 'command',
                                             'disturbance')}
    if lockstep:
        signals = {key: clocked.lockstep_series(records[key], plan.streams[key])
                   if key in plan.streams else [] for key in signals}
    if scenario.controlled_output in model_states and records['state']:
        output = Series.of((s, v) for s, v, _ in records['state'])
        how = 'the plant output at its frame stamps (state messages)'
    elif lockstep:
        frames = clocked.Stream('output', to_ns(scenario.publish_period))
        output = Series.of(clocked.lockstep_series(records['output'], frames))
        how = 'the plant output at its frame instants (by count)'
    else:
        output = Series.of(records['output'])
        how = 'the plant output at its arrival'
    if lockstep:
        note = ('online, lockstep over ROS 2 topics: ' + how + ', the other signals at the '
                'instants of their producers (by count)')
    else:
        note = (f"online, {'paced simulated' if plan.clocked else 'real'} time over ROS 2 "
                'topics: ' + how + ', the other signals at their arrival at the monitor')
    extra = {'stamps': np.array([s for s, _, _ in records['state']]),
             'stamp_arrivals': np.array([a for _, _, a in records['state']]),
             'diagnostics': records['diagnostics'], 'clock': plan.clock}
    if lockstep and wall:
        extra['hops'] = clocked.hop_times(wall, plan, scenario)
    return Trace(mode='online', output=output, setpoint=Series.of(signals['setpoint']),
                 measurement=Series.of(signals['measurement']),
                 command=Series.of(signals['command']),
                 disturbance=(Series.of(signals['disturbance'])
                              if scenario.disturbance_input else None),
                 note=note, extra=extra)
