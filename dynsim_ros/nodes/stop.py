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

import contextlib
import faulthandler
import signal

#: The signals that stop a node cleanly (exit status 0).
SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: The signal that makes our executables print every thread's Python stack to stderr
#: and go on (a process that does not stop can be asked where it is before a kill).
STACK_SIGNAL = signal.SIGUSR1


class StopSignals:
    """SIGINT and SIGTERM handlers that note a stop request; installed when made."""

    def __init__(self):
        self.requested = False
        self._previous = {sig: signal.signal(sig, self._note) for sig in SIGNALS}

    def _note(self, signum, frame):
        """Handle a signal: note the request, nothing else."""
        self.requested = True

    def ignore(self):
        """Ignore further stop signals (the stop is under way): :func:`ignore`."""
        self.requested = True
        ignore()

    def restore(self):
        """Put back the handlers that were there before."""
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def ignore():
    """
    Ignore SIGINT and SIGTERM from now on; call it outside a signal handler.

    The current handlers must not raise.  CPython prints a traceback
    ("Signal N ignored due to race condition") for a signal caught but not
    yet handled when its handler becomes ``SIG_IGN``.  So the signals are
    blocked first (``pthread_sigmask`` runs the pending handlers, which only
    note), then ignored (the kernel drops one that came meanwhile), then
    unblocked.  Python keeps ``SIG_IGN`` to the end of the process, its
    finalisation included.
    """
    signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        for sig in SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


_process = None


def install() -> StopSignals:
    """Install the process's stop handlers (once, in the main thread) and return them."""
    global _process
    if _process is None:
        _process = StopSignals()
        faulthandler.register(STACK_SIGNAL, all_threads=True)
    return _process


@contextlib.contextmanager
def handling():
    """
    Give the process's :class:`StopSignals` to a ``with`` block, or new ones.

    New ones (a node run in a process that is not our console script, e.g.
    a test) are installed for the block and the old handlers put back after.
    """
    if _process is not None:
        yield _process
        return
    stop = StopSignals()
    try:
        yield stop
    finally:
        stop.restore()
