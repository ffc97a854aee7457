"""
Running a campaign's runs on a Dask cluster: a local one of processes, or an existing one.

One code path: without a scheduler address a ``distributed.LocalCluster`` of
``workers`` processes (one thread each) starts on this machine; with one the
runs go to that cluster's workers.  The runs are sent in chunks of
consecutive indices (:func:`chunks`), each a task of
:func:`dynsim_ros.campaign.runner.run_chunk`; what a run gives depends on its
index alone, so neither the chunking nor the worker that ran it changes
the table.  Needs the ``dask`` and ``distributed`` packages
(:data:`REQUIREMENTS`).
"""

import importlib
import logging
import os

from dynsim_ros.campaign.runner import run_chunk

#: The Python packages that running a campaign needs, with what for.
REQUIREMENTS = {'dask': 'the task graph', 'distributed': 'the cluster of workers',
                'tqdm': 'the progress bar'}

#: How to install them.
INSTALL = "pip install 'dask[distributed]' tqdm pyarrow"

#: Chunks per worker an offline campaign is split into (progress and load balance).
CHUNKS_PER_WORKER = 20


class ClusterError(RuntimeError):
    """The cluster could not be reached or started; the message says why."""


def missing(packages):
    """Return the ones of ``packages`` that cannot be imported here."""
    absent = []
    for name in packages:
        try:
            importlib.import_module(name)
        except ImportError:
            absent.append(name)
    return absent


def chunks(total, workers, mode):
    """
    Return the runs split into chunks of consecutive indices.

    A lockstep run is a chunk of its own (it takes seconds); offline runs
    go ``CHUNKS_PER_WORKER`` chunks per worker.
    """
    size = 1 if mode == 'lockstep' else max(1, total // (max(1, workers) * CHUNKS_PER_WORKER))
    return [list(range(i, min(i + size, total))) for i in range(0, total, size)]


def default_workers():
    """Return the number of local workers by default: the cores of this machine."""
    return os.cpu_count() or 1


def _client(workers, scheduler):
    """Return ``(client, cluster)``: connected to ``scheduler``, or to a new local cluster."""
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout='20s'), None
        except (OSError, TimeoutError) as err:
            raise ClusterError(f'--scheduler {scheduler}: cannot connect: {err}') from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def execute(campaign, indices=None, *, workers=None, scheduler=None, response=False,
            progress=None):
    """
    Run a campaign's runs on a Dask cluster; return their RunResults (any order).

    Parameters
    ----------
    campaign : dynsim_ros.campaign.spec.Campaign
        The loaded campaign.
    indices : sequence of int, optional
        The runs (default: all).
    workers : int, optional
        Local worker processes (default: :func:`default_workers`); not with ``scheduler``.
    scheduler : str, optional
        Address of an existing cluster's scheduler, e.g. ``tcp://host:8786``.
    response : bool
        Also gather each run's output after the step.
    progress : callable, optional
        Called with each finished chunk's list of RunResults.

    Raises
    ------
    ClusterError
        When the scheduler cannot be reached.

    """
    indices = list(range(campaign.total)) if indices is None else list(indices)
    workers = default_workers() if workers is None else int(workers)
    from distributed import as_completed
    client, cluster = _client(workers, scheduler)
    try:
        count = workers if cluster is not None else max(1, sum(client.nthreads().values()))
        parts = [[indices[i] for i in chunk]
                 for chunk in chunks(len(indices), count, campaign.mode)]
        futures = [client.submit(run_chunk, campaign, part, response, pure=False)
                   for part in parts]
        results = []
        for future in as_completed(futures):
            batch = future.result()
            results += batch
            if progress is not None:
                progress(batch)
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
