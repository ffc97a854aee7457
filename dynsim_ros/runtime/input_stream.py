"""
The samples a plant receives on its input topics, without ROS.

Every accepted sample is kept with the clock time it arrived [ns] (as long
as a frame may still need it), so the input "at time ``t``" is the latest
sample that had arrived by ``t``: the value a sampler running exactly at
``t`` would have read, independent of how late the plant's own wake-up is.

- A sample that is not a finite number, or lies outside the input's
  allowed range, is rejected and counted; the previous sample stays in force.
- An input with no sample yet, or whose latest sample is older than
  ``timeout`` (0 = never stale), takes its failsafe value.
- For monitoring, an input that has never had a sample counts as stale
  once the plant has run ``timeout`` without one (measured from
  :meth:`InputStream.start`), so a missing controller shows up, while a
  plant that is just starting does not warn at once.
"""

import bisect
import math
import numbers

import numpy as np


class InputStream:
    """
    Time-stamped samples of a plant's inputs.

    Parameters
    ----------
    names : sequence of str
        The inputs, in the model's order.
    ranges : sequence of (float, float)
        Allowed ``(low, high)`` of each input's samples.
    failsafe : sequence of float, optional
        Value of each input when stale or before its first sample; empty or
        None for zeros.
    timeout : int
        Age [ns] beyond which a sample is stale; 0 = never stale.

    """

    def __init__(self, names, ranges, failsafe=None, timeout=0):
        self.names = tuple(names)
        self.ranges = tuple((float(lo), float(hi)) for lo, hi in ranges)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.failsafe = failsafe
        self.timeout = timeout
        self.accepted = dict.fromkeys(self.names, 0)
        self.rejected = dict.fromkeys(self.names, 0)
        self._times = [[] for _ in self.names]
        self._values = [[] for _ in self.names]
        self._since = None

    @property
    def failsafe(self):
        """Return the failsafe value of each input (a new array)."""
        return self._failsafe.copy()

    @failsafe.setter
    def failsafe(self, values):
        """Set the failsafe values; empty or None means zeros."""
        values = tuple(values or ())
        if values and len(values) != len(self.names):
            raise ValueError(f'failsafe values {list(values)} do not match the '
                             f'{len(self.names)} inputs {", ".join(self.names)}')
        self._failsafe = np.array(values, dtype=float) if values else np.zeros(len(self.names))

    def start(self, now):
        """Note the time the plant starts running [ns] (for never-received inputs)."""
        self._since = int(now)

    def offer(self, name, value, now, ordered=True):
        """
        Take one sample of input ``name`` that arrived at ``now`` [ns].

        With ``ordered`` (the default) a time before a kept sample of any
        input means the clock went back (:meth:`clock_reset`); with False the
        times are the samples' own (lockstep) and only each input's own
        order matters.

        Returns
        -------
        str or None
            None when accepted; otherwise why the sample was ignored (it is
            counted in :attr:`rejected`, an accepted one in :attr:`accepted`).

        """
        i = self._index[name]
        low, high = self.ranges[i]
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            reason = f'{value!r} is not a number'
        elif not math.isfinite(value):
            reason = f'{value!r} is not finite'
        elif not low <= value <= high:
            reason = f'{value!r} is outside the allowed range [{low:g}, {high:g}]'
        else:
            now = int(now)
            if ordered and any(t and now < t[-1] for t in self._times):
                # Arrived "before" a kept sample: the clock went back.
                self.clock_reset(now)
            self._times[i].append(now)
            self._values[i].append(float(value))
            self.accepted[name] += 1
            return None
        self.rejected[name] += 1
        return reason

    def refuse(self, name, until, value):
        """
        Refuse the samples of ``name`` that arrived by ``until`` [ns]; ``value`` stays in force.

        For a sample that passed :meth:`offer` but made a frame's result not
        finite: the kept samples up to ``until`` become one sample of
        ``value`` (the value in force before) with the arrival time of the
        first of them, and the refusal is counted in :attr:`rejected`.
        Later samples stay.
        """
        i = self._index[name]
        times, values = self._times[i], self._values[i]
        k = bisect.bisect_right(times, int(until))
        if k == 0:
            return
        self._times[i] = [times[0]] + times[k:]
        self._values[i] = [float(value)] + values[k:]
        self.accepted[name] -= 1
        self.rejected[name] += 1

    def latest(self, name):
        """Return ``(value, arrival time [ns])`` of the latest sample, or None."""
        i = self._index[name]
        if not self._times[i]:
            return None
        return self._values[i][-1], self._times[i][-1]

    def sample(self, t):
        """
        Return the input vector in force at time ``t`` [ns].

        Each input is its latest sample that had arrived by ``t``, or its
        failsafe value when there is none or it is older than the timeout.
        """
        u = self._failsafe.copy()
        t = int(t)
        for i in range(len(self.names)):
            times = self._times[i]
            k = bisect.bisect_right(times, t) - 1
            if k < 0:
                continue
            if self.timeout > 0 and t - times[k] > self.timeout:
                continue
            u[i] = self._values[i][k]
        return u

    def age(self, name, now):
        """Return the age [s] of the latest sample of ``name`` at ``now`` [ns], or None."""
        latest = self.latest(name)
        return None if latest is None else max(int(now) - latest[1], 0) * 1e-9

    def stale(self, name, now):
        """Return whether input ``name`` takes its failsafe value for staleness at ``now``."""
        if self.timeout <= 0:
            return False
        latest = self.latest(name)
        since = latest[1] if latest is not None else self._since
        return since is not None and int(now) - since > self.timeout

    def prune(self, before):
        """Forget samples superseded before time ``before`` [ns] (keep the one then in force)."""
        before = int(before)
        for i in range(len(self.names)):
            times = self._times[i]
            k = bisect.bisect_right(times, before) - 1
            if k > 0:
                del times[:k]
                del self._values[i][:k]

    def clock_reset(self, now):
        """
        Handle a clock that went back to ``now`` [ns].

        The latest sample of each input stays in force, as if it had arrived
        at ``now``; older ones are forgotten.
        """
        for i in range(len(self.names)):
            if self._times[i]:
                self._times[i] = [int(now)]
                self._values[i] = [self._values[i][-1]]
        if self._since is not None:
            self._since = int(now)
