"""
The run description ``loop --record`` writes into its bag as MCAP metadata records.

:func:`run_metadata` (at the start: the scenario, its files and parameters, the
seeds, the software), :data:`PARAMS_RECORD` (every node's parameters as it
applies them) and :func:`end_metadata` (each node's exit status).  Read back by
:mod:`dynsim_ros.loop.online.replay`.  No ROS.
"""

import json
import pathlib
import time

from dynsim_ros.recording.runinfo import software

#: Name of the MCAP metadata record that describes the run (written at its start).
RUN_RECORD = 'dynsim_run'
#: Name of the MCAP metadata record of every node's parameters as it applies them
#: (asked over its parameter services once the loop is connected; JSON by node).
PARAMS_RECORD = 'dynsim_node_parameters'
#: Name of the MCAP metadata record written when the run has ended.
RUN_END_RECORD = 'dynsim_run_end'
#: How the loop's time is kept in a run recorded by ``loop``.
CLOCK_MODE = 'system'


def _seeds(scenario):
    """Return ``{role.seed: value}`` of the nodes that have a seed parameter."""
    return {f'{role}.seed': values['seed'] for role, values in scenario.params.items()
            if 'seed' in values}


def run_metadata(scenario, origin_ns, logdir=''):
    """
    Return the :data:`RUN_RECORD` metadata of a run (``{str: str}``).

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario as loaded (files, parameters, duration).
    origin_ns : int
        The monitor's time origin [ns since the epoch].
    logdir : str, optional
        Where the nodes' logs go.

    """
    meta = {
        'scenario': scenario.name,
        'duration': repr(float(scenario.duration)),
        'files': json.dumps([str(p) for p in scenario.files]),
        'params': json.dumps(scenario.params, default=str, sort_keys=True),
        'integrator': str(scenario.plant_setting('integrator')),
        'step_size': repr(float(scenario.step_size)),
        'clock': CLOCK_MODE,
        'seeds': json.dumps(_seeds(scenario), sort_keys=True),
        'origin_ns': str(int(origin_ns)),
        'logdir': str(logdir),
        'created': time.strftime('%Y-%m-%dT%H:%M:%S%z'),
    }
    for i, path in enumerate(scenario.files):
        try:
            meta[f'file.{i}'] = pathlib.Path(path).read_text()
        except OSError:
            meta[f'file.{i}'] = ''
    meta.update(software())
    return meta


def end_metadata(codes):
    """Return the :data:`RUN_END_RECORD` metadata: each node's exit status (JSON)."""
    return {'exit_codes': json.dumps(codes, sort_keys=True)}
