"""
How our executables stop: SIGINT and SIGTERM only request it.

A handler of :class:`StopSignals` raises nothing and touches nothing of
ROS: a signal that comes inside a callback, inside rclpy's conversion of a
message, while a node is being built or while Python is still importing
interrupts none of them.  The owner polls :attr:`StopSignals.requested`
and stops outside any callback, after :meth:`StopSignals.ignore`, so that a
second signal (launch sends SIGINT, then may send SIGTERM) cannot interrupt
the teardown.  This module imports nothing heavy: the console scripts
(:mod:`dynsim_ros.nodes.entry`) install the handlers before rclpy or numpy
are imported.
"""

import signal

#: The signals that stop a node cleanly (exit status 0).
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """SIGINT and SIGTERM handlers that note a stop request; installed when made."""

    def __init__(self):
        self.requested = False
        self._previous = {sig: signal.signal(sig, self._note) for sig in SIGNALS}

    def _note(self, signum, frame):
        """Handle a signal: note the request, nothing else."""
        self.requested = True

    def ignore(self):
        """Ignore further stop signals (the stop is under way)."""
        self.requested = True
        for sig in SIGNALS:
            signal.signal(sig, signal.SIG_IGN)

    def restore(self):
        """Put back the handlers that were there before."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


_process = None


def install() -> StopSignals:
    """Install the process's stop handlers (once, in the main thread) and return them."""
    global _process
    if _process is None:
        _process = StopSignals()
    return _process


def handlers():
    """
    Return ``(stop, owned)``: the process's :class:`StopSignals` if installed, else new ones.

    ``owned`` is True for new ones, which the caller restores when done (a
    node run in a process that is not our console script, e.g. a test).
    """
    if _process is not None:
        return _process, False
    return StopSignals(), True
