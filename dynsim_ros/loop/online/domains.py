"""
Free ROS domains on this machine, taken with lock files (ROS-free).

A process that needs a ROS domain of its own (a test run, one lockstep run
of a campaign) takes one: :func:`take` locks ``/tmp/dynsim_ros_domain_<id>.lock``
with ``flock`` and holds it as long as the returned file is open; another
process asking for a domain skips the locked ones.  A process that dies
releases its lock with it, so no stale lock outlives its holder.
"""

import fcntl

#: Domains handed out.  Fast DDS gives domain d the ports 7400 + 250 d + 0..11 + 2 p
#: (participant p); 232 is the last domain whose ports stay below 65536 (with up to 62
#: participants).  Below 30 is left to people's own fixed choices.
DOMAINS = range(30, 233)

#: Lock file of a domain, held by the process that uses it for its lifetime.
LOCK = '/tmp/dynsim_ros_domain_{}.lock'


class NoFreeDomain(RuntimeError):
    """Every domain of :data:`DOMAINS` is taken (or a pinned one is); the message says so."""


def take(domain):
    """Return an open file holding the lock of ``domain``, or None if it is taken."""
    handle = open(LOCK.format(domain), 'a')
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return None
    return handle


def allocate(pinned=None):
    """
    Return ``(domain, lock)``: a ROS domain no other process on this machine holds.

    Parameters
    ----------
    pinned : int, optional
        Take exactly this domain.

    Returns
    -------
    tuple of (int, file)
        The domain and its lock; close the file to release the domain.

    Raises
    ------
    NoFreeDomain
        When ``pinned`` is held by another process, or every domain is.

    """
    if pinned is not None:
        lock = take(int(pinned))
        if lock is None:
            raise NoFreeDomain(f'ROS domain {pinned}: another process holds '
                               f'{LOCK.format(pinned)}')
        return int(pinned), lock
    for domain in DOMAINS:
        lock = take(domain)
        if lock is not None:
            return domain, lock
    raise NoFreeDomain(f'no free ROS domain in {DOMAINS.start}..{DOMAINS.stop - 1}: every '
                       f'{LOCK.format("<id>")} is held')
