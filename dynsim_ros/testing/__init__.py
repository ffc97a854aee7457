"""
Test a controller against the package's plants from pytest: :func:`run_loop`.

:func:`run_loop` runs one scenario exactly as the ``loop`` command does (it
runs the installed ``loop`` executable, so every node is a process of its
own) with ``--json`` and ``--csv`` into a directory, and returns a
:class:`LoopResult` read from them.  The pytest plugin
(:mod:`dynsim_ros.testing.plugin`, registered as an entry point) gives the
``dynsim_loop`` fixture.  Guide: the README's HIL section and
``examples/hil``.
"""

from dynsim_ros.loop.online.loop_run import (  # noqa: F401 (the public API)
    command_text, loop_argv, LoopError, LoopResult, run_loop)


# Robustness campaigns (doc/campaign.md): the table of a whole campaign file.

def run_campaign(path, *, workers=None, scheduler=None, out=None):
    """
    Run every run of a campaign file as ``campaign FILE`` does; return the table.

    Parameters
    ----------
    path : str or pathlib.Path
        The campaign file.
    workers : int, optional
        Local worker processes (default: the cores).
    scheduler : str, optional
        A Dask scheduler's address (``tcp://host:8786``) to run on instead.
    out : str or pathlib.Path, optional
        Directory for ``runs.csv`` and ``runs.parquet``.

    Returns
    -------
    dict of str to numpy.ndarray
        One row per run: ``run``, the varied keys, ``metric.<name>``,
        ``requirement.<key>``, ``passed``, ``healthy`` (``pandas.DataFrame(table)``
        makes a frame of it).

    Raises
    ------
    dynsim_ros.campaign.CampaignError
        For a campaign file that cannot run (the message names the key).

    """
    from dynsim_ros.campaign import run
    return run(path, workers=workers, scheduler=scheduler, out=out).table
