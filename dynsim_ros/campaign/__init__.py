"""
Robustness campaigns: one scenario over a distribution of plants, sensors and faults.

A campaign file (:mod:`dynsim_ros.campaign.spec`, schema in ``doc/campaign.md``)
names a scenario, how many runs, a seed, the node parameters to vary and
scheduled faults with drawn values.  :func:`run` runs them all on a Dask
cluster (:mod:`dynsim_ros.campaign.execution`: local processes or an
existing cluster), each run as ``loop`` runs it
(:mod:`dynsim_ros.campaign.runner`), and gathers the table
(:mod:`dynsim_ros.campaign.table`).  The ``campaign`` command is
:mod:`dynsim_ros.cli.campaign`; ``dynsim_ros.testing.run_campaign`` the
same from Python.  Everything but the runner's lockstep runs is ROS-free.
"""

from dataclasses import dataclass
import time

from dynsim_ros.campaign.spec import Campaign, CampaignError, load_campaign

__all__ = ['Campaign', 'CampaignError', 'load_campaign', 'Outcome', 'run']


@dataclass
class Outcome:
    """
    A finished campaign.

    Attributes
    ----------
    campaign : Campaign
        The loaded file.
    table : dict of str to numpy.ndarray
        One row per run (:mod:`dynsim_ros.campaign.table`).
    results : list of dynsim_ros.campaign.runner.RunResult
        The runs, in run order (their ``loop`` records and, if asked, responses).
    elapsed : float
        Wall seconds of the runs, the cluster's start included.

    """

    campaign: Campaign
    table: dict
    results: list
    elapsed: float


def run(campaign, *, workers=None, scheduler=None, out=None, response=False, progress=None):
    """
    Run every run of a campaign and return the :class:`Outcome`.

    Parameters
    ----------
    campaign : Campaign or str or pathlib.Path
        A loaded campaign, or the path of its file.
    workers, scheduler, response, progress
        As :func:`dynsim_ros.campaign.execution.execute`.
    out : str or pathlib.Path, optional
        Directory to write ``runs.csv`` and ``runs.parquet`` into.

    Raises
    ------
    CampaignError
        For a campaign file that cannot run.
    dynsim_ros.campaign.execution.ClusterError
        When the cluster cannot be reached.

    """
    from dynsim_ros.campaign import table as tables
    from dynsim_ros.campaign.execution import execute
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    started = time.monotonic()
    results = execute(campaign, workers=workers, scheduler=scheduler, response=response,
                      progress=progress)
    elapsed = time.monotonic() - started
    results = sorted(results, key=lambda r: r.index)
    table = tables.build(campaign, results)
    if out is not None:
        tables.write(out, table)
    return Outcome(campaign, table, results, elapsed)
