"""
One run of a campaign, by its index: what a worker does.

:func:`run_one` writes the run's parameters file
(:meth:`~dynsim_ros.campaign.spec.Campaign.overrides`) and runs the scenario
with it as ``loop`` does: ``offline`` in this process (the offline loop,
:mod:`dynsim_ros.loop.offline`, judged by :func:`~dynsim_ros.loop.judging.evaluation.evaluate`),
``lockstep`` as a ``loop --clock lockstep`` process in a ROS domain of its
own (:mod:`dynsim_ros.loop.online.domains`).  Its answer is the run's ``loop --json``
record, so a run's numbers are those ``campaign FILE --run INDEX`` prints.
:func:`run_chunk` runs several (one task of a worker).  A scenario file
travels as its text and is written next to the run's parameters file, so a
worker on another host needs only the package.
"""

from dataclasses import dataclass
import pathlib
import tempfile

from dynsim_ros.campaign.spec import write_overrides
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate, EvaluationError
from dynsim_ros.loop.output import results
from dynsim_ros.loop.scenario import load, scenario_name, ScenarioError
from dynsim_ros.params.spec import ParameterError

#: ``loop``'s exit status of a configuration error and of a run that was not healthy.
CONFIG_ERROR, UNHEALTHY = 2, 3


@dataclass
class RunResult:
    """
    What one run gave.

    Attributes
    ----------
    index : int
        The run.
    record : dict
        Its ``loop --json`` record (metrics, requirements, passed, healthy, problems).
    response : tuple of (numpy.ndarray, numpy.ndarray) or None
        Time after the step [s] and the controlled output, when asked for.

    """

    index: int
    record: dict
    response: tuple = None


def scenario_argument(campaign, directory):
    """Return the scenario as ``loop`` takes it here: its name, or a copy of its file."""
    if campaign.scenario_text is None:
        return campaign.scenario
    path = pathlib.Path(directory) / pathlib.Path(campaign.scenario).name
    if not path.is_file():
        path.write_text(campaign.scenario_text)
    return str(path)


def _offline(scenario_arg, params, duration, response):
    """Run one offline loop as ``loop --offline``; return ``(record, response)``."""
    name = scenario_name(scenario_arg)
    try:
        scenario = load(scenario_arg, (params,), duration)
        passive = None
        if scenario.disturbance_input:
            passive = offline.passive_peak(scenario)[0]
        trace = offline.run(scenario)
        evaluation = evaluate(scenario, trace, passive)
    except EvaluationError as err:
        return results.error_record(name, f'the run cannot be judged: {err}',
                                    status=UNHEALTHY), None
    except (ScenarioError, ParameterError, ValueError) as err:
        return results.error_record(name, str(err), status=CONFIG_ERROR), None
    record = results.run_record(scenario, trace, evaluation, status=0)
    curve = None
    if response:
        table = results.trace_table(scenario, trace, evaluation.step_time)
        curve = (table['t'] - evaluation.step_time, table['output'])
    return record, curve


def _lockstep(campaign, index, scenario_arg, params, response, directory):
    """Run one ``loop --clock lockstep`` process in a domain of its own."""
    from dynsim_ros.loop.online.domains import allocate, NoFreeDomain
    from dynsim_ros.loop.online.loop_run import LoopError, run_loop
    name = scenario_name(scenario_arg)
    try:
        domain, lock = allocate()
    except NoFreeDomain as err:
        return results.error_record(name, str(err), status=UNHEALTHY), None
    try:
        result = run_loop(scenario_arg, clock='lockstep',
                          controller_command=campaign.controller_command_of(index) or None,
                          params_files=(params,), duration=campaign.duration,
                          domain_id=domain, directory=pathlib.Path(directory) / 'loop')
    except (LoopError, ScenarioError, ValueError) as err:
        return results.error_record(name, str(err), status=UNHEALTHY), None
    finally:
        lock.close()
    curve = None
    if response and result.trace.get('t') is not None and result.record.get('step'):
        step_time = result.record['step']['time']
        curve = (result.trace['t'] - step_time, result.trace['output'])
    return result.record, curve


def run_one(campaign, index, response=False):
    """
    Run run ``index`` of ``campaign``; return its :class:`RunResult`.

    Parameters
    ----------
    campaign : dynsim_ros.campaign.spec.Campaign
        The loaded campaign.
    index : int
        The run, ``0 .. campaign.total - 1``.
    response : bool
        Also return the controlled output after the step (for the envelope plot).

    """
    with tempfile.TemporaryDirectory(prefix='dynsim_campaign_run_') as tmp:
        scenario_arg = scenario_argument(campaign, tmp)
        params = write_overrides(campaign, index, tmp)
        if campaign.mode == 'offline':
            record, curve = _offline(scenario_arg, params, campaign.duration, response)
        else:
            record, curve = _lockstep(campaign, index, scenario_arg, params, response, tmp)
    return RunResult(int(index), record, curve)


def run_chunk(campaign, indices, response=False):
    """Run several runs one after another; return their :class:`RunResult` list."""
    return [run_one(campaign, i, response) for i in indices]
