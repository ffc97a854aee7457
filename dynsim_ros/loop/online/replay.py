"""
A closed-loop run recorded in a bag, read back and judged again.

The run description ``loop --record`` writes is
:mod:`dynsim_ros.recording.run_record`; :func:`scenario_from_bag` rebuilds the
scenario from it (or loads a given one); :func:`read_run` feeds the recorded
messages to the monitor's record keeping and judges them with
:func:`dynsim_ros.loop.judging.verdict.judge`, as a live run is judged.  Needs rclpy (to
deserialise).  Manual: ``doc/recording.md``.
"""

import json
import pathlib
import tempfile

from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES, ScenarioError
from dynsim_ros.recording.bag import read_bag
from dynsim_ros.recording.run_record import RUN_END_RECORD, RUN_RECORD


class ReplayError(ValueError):
    """A bag that cannot be judged (no scenario, no step); the message says why."""


def scenario_from_bag(metadata, given=None, params_files=(), duration=None):
    """
    Return the scenario of a recorded run.

    Parameters
    ----------
    metadata : dict
        The bag's metadata records.
    given : str, optional
        A scenario name (``tank``, ...) or a scenario file; without it the
        scenario is rebuilt from the recorded files' text.
    params_files : sequence of str, optional
        Extra parameters files (with ``given``).
    duration : float, optional
        Judged seconds after the step instead of the recorded (or the file's) one.

    Raises
    ------
    ReplayError
        When there is neither a scenario given nor one recorded.
    ScenarioError
        For a scenario that cannot be loaded.

    """
    run = metadata.get(RUN_RECORD)
    if given is None:
        if not run:
            raise ReplayError('the bag has no run description (it was not recorded by '
                              "'loop --record'); give the scenario with --scenario NAME|FILE")
        files = json.loads(run.get('files', '[]'))
        if duration is None:
            duration = float(run['duration'])
        if not files:
            raise ReplayError('the run description names no parameters files')
        # The files as they were at the run, rebuilt in a scratch directory for the loader.
        with tempfile.TemporaryDirectory(prefix='dynsim_report_') as tmp:
            paths = []
            for i, original in enumerate(files):
                path = pathlib.Path(tmp) / f'{i}_{pathlib.Path(original).name}'
                path.write_text(run.get(f'file.{i}', ''))
                paths.append(str(path))
            scenario = load_scenario(run['scenario'], paths[1:] + list(params_files),
                                     duration, path=paths[0])
        scenario.files = tuple(files)
        return scenario
    if run and duration is None:
        duration = float(run['duration'])
    if given in SCENARIO_NAMES:
        return load_scenario(given, params_files, duration)
    path = pathlib.Path(given)
    if not path.is_file():
        raise ScenarioError(f"--scenario '{given}': neither a scenario name "
                            f"({', '.join(SCENARIO_NAMES)}) nor a file")
    name = path.stem[len('scenario_'):] if path.stem.startswith('scenario_') else path.stem
    return load_scenario(name, params_files, duration, path=str(path))


def read_run(path, scenario, messages=None, metadata=None):
    """
    Return ``(trace, health)`` of the run recorded in a bag.

    Parameters
    ----------
    path : str or pathlib.Path
        The bag directory (or its ``.mcap`` file).
    scenario : dynsim_ros.loop.scenario.Scenario
        The run's scenario (:func:`scenario_from_bag`).
    messages, metadata : optional
        What :func:`dynsim_ros.recording.bag.read_bag` returned, if already read.

    Raises
    ------
    ReplayError
        When the bag has none of the loop's messages or no step.

    """
    from dynsim_ros.loop.judging.verdict import judge
    from dynsim_ros.loop.online.monitor import LoopRecords
    from dynsim_ros.nodes.recorder import message_class
    from rclpy.serialization import deserialize_message
    if messages is None:
        messages, metadata, _ = read_bag(path)
    run = (metadata or {}).get(RUN_RECORD) or {}
    end = (metadata or {}).get(RUN_END_RECORD)
    if 'origin_ns' in run:
        origin = int(run['origin_ns'])
    elif messages:
        origin = min(m.log_time for m in messages)
    else:
        raise ReplayError(f"the bag '{path}' has no messages")
    keeper = LoopRecords(scenario, origin)
    handlers = keeper.handlers()
    classes = {}
    used = 0
    for msg in messages:
        handler = handlers.get(msg.topic)
        if handler is None:
            continue
        type_name, callback = handler
        if msg.type_name and msg.type_name != type_name:
            raise ReplayError(f"topic '{msg.topic}' is recorded as {msg.type_name}; the loop "
                              f'publishes {type_name} there')
        cls = classes.get(type_name) or classes.setdefault(type_name, message_class(type_name))
        callback(deserialize_message(msg.data, cls), {'received_timestamp': msg.log_time})
        used += 1
    if not used:
        raise ReplayError(f"the bag '{path}' has none of the topics of scenario "
                          f"'{scenario.name}' ({', '.join(sorted(handlers))})")
    step = scenario.step
    key = 'disturbance' if step.kind == 'disturbance' else 'setpoint'
    arrivals = [t for t, v in keeper.records[key]
                if abs(v - step.final) < abs(v - step.initial)]
    if not arrivals:
        raise ReplayError(f'no {step.kind} step to {step.final:g} was recorded on '
                          f"'{scenario.namespace}/{step.topic}'")
    codes = json.loads(end['exit_codes']) if end and 'exit_codes' in end else None
    return judge(scenario, keeper.records, arrivals[0], codes, run.get('logdir') or None)
