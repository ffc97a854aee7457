"""
Sensor faults: what a faulty instrument reports instead, ROS-free.

A :class:`SensorFault` acts on each measurement the sensor would report,
``y``, at the end of the sensor chain; ``k`` counts the samples since the
fault began (0 at the first faulted sample) and ``T`` is the sample time:

- ``none``: ``y``;
- ``stuck``: the last measurement reported before the fault began, held
  (``y`` itself if there was none);
- ``offset``: ``y + fault_offset``;
- ``drift``: ``y + fault_drift_rate * k T`` (a ramp from 0 at the first
  faulted sample, units per second);
- ``gain``: ``fault_gain * y``;
- ``noise``: ``y + fault_noise_stddev * n(k)``, ``n`` standard normal from
  its own random stream (seeded from the sensor's ``seed``, drawn at every
  sample, so the sensor's own noise does not change);
- ``dropout``: nothing is reported;
- ``spike``: ``y + fault_spike`` at the first faulted sample only, then ``y``.

A measurement that is not there (delay line filling, random dropout) stays
absent, except that a ``stuck`` sensor keeps reporting its held value.
"""

from dynsim_ros.params.spec import Param

#: The sensor fault kinds, ``none`` first.
SENSOR_FAULTS = ('none', 'stuck', 'offset', 'drift', 'gain', 'noise', 'dropout', 'spike')

#: The sensor's fault parameters (``fault`` and its own ones).
SENSOR_FAULT_PARAMETERS = (
    Param('fault', 'none', 'sensor fault in force', kind='str', choices=SENSOR_FAULTS),
    Param('fault_offset', 0.0, 'offset fault: constant added to the measurement'),
    Param('fault_drift_rate', 0.0, 'drift fault: rate of the ramp added to the measurement '
          '(units of the measurement per second)', unit='1/s'),
    Param('fault_gain', 1.0, 'gain fault: factor on the measurement'),
    Param('fault_noise_stddev', 0.0, 'noise fault: standard deviation of the extra noise',
          minimum=0.0),
    Param('fault_spike', 0.0, 'spike fault: size of the one-sample spike'),
)


class SensorFault:
    """
    The fault of one sensor.

    Parameters
    ----------
    rng : numpy.random.Generator
        The fault noise stream.

    Attributes
    ----------
    kind : str
        The fault in force.
    samples : int
        Samples since it began (``k`` of the next faulted sample).
    suppressed : int
        Measurements not reported because of ``dropout``.

    """

    def __init__(self, rng):
        self.kind = 'none'
        self.samples = 0
        self.suppressed = 0
        self._rng = rng
        self._held = None
        self._last = None

    def start(self, kind):
        """Put ``kind`` in force from the next sample (a new kind starts over)."""
        if kind != self.kind:
            self.kind = kind
            self.samples = 0
            self._held = self._last

    def apply(self, y, params):
        """
        Return what the sensor reports for measurement ``y`` (None: nothing).

        ``params`` are the sensor's parameter values (``fault_*`` and
        ``sample_time``).  Call it once per sample.
        """
        noise = float(self._rng.standard_normal())
        kind = self.kind
        k = self.samples
        if kind != 'none':
            self.samples += 1
        if kind == 'stuck':
            if self._held is None:
                self._held = y
            return self._held
        if y is None:
            return None
        if kind == 'offset':
            y = y + params['fault_offset']
        elif kind == 'drift':
            y = y + params['fault_drift_rate'] * k * params['sample_time']
        elif kind == 'gain':
            y = params['fault_gain'] * y
        elif kind == 'noise':
            y = y + params['fault_noise_stddev'] * noise
        elif kind == 'dropout':
            self.suppressed += 1
            return None
        elif kind == 'spike' and k == 0:
            y = y + params['fault_spike']
        self._last = y
        return y
