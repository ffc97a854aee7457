"""
A sampled sensor: what an instrument reports of a true value, ROS-free.

:class:`SensorModel` is called once per ``sample_time`` ``T`` with the
latest true value ``x(k)`` at ``t(k) = t(0) + k T`` and returns the
measurement ``y(k)``, or ``None`` when there is none at that sample.  Every
part is optional; at its default a part does nothing, so the default sensor
reports ``y(k) = x(k)``.  The parts act in this order:

1. **Lag and gain** (Klee & Allen, section 2.5): ``taus xs' + xs = Ks x``
   with ``Ks`` = ``gain`` and ``taus`` = ``time_constant``.  The lag is a
   :class:`SensorLag` model stepped by the core's
   :class:`dynsim_ros.numerics.simulation.Simulation` over one ``sample_time`` per
   sample with the ``hold`` input policy and the chosen ``integrator``
   (default ``zoh``, exact for a held input on this linear lag).  The sample
   ``x(k)`` is taken as the true value over the interval that ends at
   ``t(k)``: the lag advances from ``t(k-1)`` to ``t(k)`` with ``x(k)`` held
   and ``xs(t(k))`` is the result, so as ``taus -> 0`` the lag tends to the
   no-lag output without an extra sample of delay.  With ``taus = 0``
   there is no lag: ``xs(k) = Ks x(k)``.  The lag starts in steady state at
   the first sample, ``xs(0) = Ks x(0)`` (and again after :meth:`reset`),
   so there is no start-up transient; a step from ``x(0)`` to ``x(k)`` for
   ``k >= 1`` gives ``xs(k) = Ks (x(0) + (x1 - x(0)) (1 - exp(-k T / taus)))``.
   An explicit integrator that would diverge on this lag at this
   ``sample_time`` is refused.
2. **Bias**: ``+ bias``.
3. **Noise**: ``+ noise_stddev * n(k)``, ``n(k)`` standard normal, drawn
   from ``numpy.random.default_rng`` seeded from ``seed``; ``seed < 0``
   (the default, -1) takes fresh entropy each start, ``seed >= 0`` repeats
   the same sequence on every start and after :meth:`reset`.  A number is
   drawn at every sample whatever ``noise_stddev`` is, so changing it at
   run time scales the same sequence.
4. **Quantization**: to the nearest multiple of ``quantization``
   (``q floor(v / q + 1/2)``: a value halfway between two multiples goes
   to the upper one); 0 = none.
5. **Limits**: clipped to ``[min_value, max_value]``.  The limits are exact
   values, not necessarily multiples of the quantization step.  "No limit"
   is the default of +-1e300 (a ROS double parameter cannot be infinite).
6. **Transport delay**: ``delay`` must be a whole number ``d`` of sample
   times (within 1e-6 of a sample, so ``0.3`` with ``T = 0.1`` is 3); any
   other value is refused with a message rather than rounded silently.  The
   measurement made at sample ``k`` is reported at sample ``k + d``; during
   the first ``d`` samples nothing has arrived yet and ``sample`` returns
   ``None`` (not counted as a dropout).
7. **Dropout**: each sample that would be reported is lost with
   probability ``dropout_probability`` (in [0, 1)), independently; then
   ``sample`` returns ``None`` and :attr:`SensorModel.dropped` counts it.
   Dropout uses its own random stream (also from ``seed``), so it does not
   change the noise sequence.

8. **Fault**: ``fault`` (default ``none``) and its ``fault_*`` parameters
   act on the measurement as reported, see :mod:`dynsim_ros.faults.sensor`;
   its noise is a third random stream from ``seed``.  A change of ``fault``
   starts the new fault at the next sample; :meth:`SensorModel.reset`
   restarts it.

``sample_time``, ``seed`` and ``delay`` fix the sensor's timing and random
streams and cannot change after construction (:meth:`SensorModel.update`
refuses them); the others can.
"""

import collections
import math

from dynsim_ros.faults.sensor import SENSOR_FAULT_PARAMETERS, SensorFault
from dynsim_ros.models.base import Model
from dynsim_ros.numerics.integrators import INTEGRATORS, make_integrator
from dynsim_ros.numerics.integrators.stability import ray_limit
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import NO_LIMIT, Param, ParameterError, validate_all
import numpy as np

#: Tolerance, in samples, for ``delay`` to count as a whole number of samples.
DELAY_TOLERANCE = 1e-6


class SensorLag(Model):
    """
    The first-order sensor lag ``taus xs' + xs = Ks x`` as a linear model.

    State and output ``measured`` (``xs``), input ``true_value`` (``x``).
    Its initial state is zero; :class:`SensorModel` sets the state itself.
    """

    name = 'sensor_lag'
    parameters = (
        Param('gain', 1.0, 'static gain Ks of the sensor'),
        Param('time_constant', 1.0, 'time constant taus of the sensor lag', unit='s',
              minimum=0.0, min_exclusive=True),
    )
    linear = True
    state_names = ('measured',)
    input_names = ('true_value',)
    output_names = ('measured',)

    def f(self, t, x, u):
        """Return ``xs' = (Ks x - xs) / taus``."""
        p = self.params
        return np.array([(p['gain'] * float(u[0]) - float(x[0])) / p['time_constant']])

    def g(self, t, x, u):
        """Return the lag's state ``xs``."""
        return np.array([float(x[0])])

    def initial_state(self):
        """Return zero (the sensor model sets the state at its first sample)."""
        return np.zeros(1)

    def matrices(self):
        """Return ``A = -1/taus``, ``B = Ks/taus``, ``C = 1``, ``D = 0``."""
        p = self.params
        tau = p['time_constant']
        return (np.array([[-1.0 / tau]]), np.array([[p['gain'] / tau]]),
                np.array([[1.0]]), np.zeros((1, 1)))


class SensorModel:
    """
    A sampled sensor (lag, gain, bias, noise, quantization, limits, delay, dropout).

    Parameters
    ----------
    **values
        Parameter values by name (see :attr:`parameters`); missing ones take
        their defaults.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For an unknown parameter, a value that is not allowed, or a
        combination that is not (``min_value >= max_value``, a ``delay`` that
        is not a whole number of samples, an integrator unstable on the lag).

    Attributes
    ----------
    params : dict
        The validated parameter values in force.
    samples : int
        Number of :meth:`sample` calls since construction or :meth:`reset`.
    dropped : int
        Number of measurements lost to dropout in that time.

    """

    parameters = (
        Param('sample_time', 0.1, 'time between two measurements', unit='s',
              minimum=0.0, min_exclusive=True, read_only=True),
        Param('gain', 1.0, 'static gain Ks: measured value per unit of true value'),
        Param('time_constant', 0.0, 'time constant taus of the first-order sensor lag '
              '(0 = no lag)', unit='s', minimum=0.0),
        Param('integrator', 'zoh', 'integration method of the sensor lag', kind='str',
              choices=tuple(INTEGRATORS)),
        Param('bias', 0.0, 'constant offset added to the measurement'),
        Param('noise_stddev', 0.0, 'standard deviation of the additive Gaussian noise',
              minimum=0.0),
        Param('seed', -1, 'seed of the noise and dropout random streams '
              '(negative = different every start)', kind='int', read_only=True),
        Param('quantization', 0.0, 'resolution: the measurement is rounded to the nearest '
              'multiple of it (0 = none)', minimum=0.0),
        Param('min_value', -NO_LIMIT, 'lowest value the sensor reports (default: no limit)'),
        Param('max_value', NO_LIMIT, 'highest value the sensor reports (default: no limit)'),
        Param('delay', 0.0, 'transport delay, a whole number of sample times', unit='s',
              minimum=0.0, read_only=True),
        Param('dropout_probability', 0.0, 'probability that a measurement is lost',
              minimum=0.0, maximum=1.0, max_exclusive=True),
    ) + SENSOR_FAULT_PARAMETERS

    def __init__(self, **values):
        self.params = self.validate(values)
        self._delay_samples = self.delay_samples(self.params)
        self._lag = None
        self._build_lag()
        self.reset()

    # -- parameters -------------------------------------------------------

    @classmethod
    def validate(cls, values):
        """
        Return every parameter's validated value, checking combinations too.

        Parameters
        ----------
        values : mapping
            Given values by name; missing ones take their defaults.

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            As for the constructor.

        """
        p = validate_all(cls.parameters, values)
        if p['min_value'] >= p['max_value']:
            raise ParameterError('max_value', p['max_value'],
                                 f"a number > min_value ({p['min_value']:g})")
        cls.delay_samples(p)
        if p['time_constant'] > 0.0:
            cls._check_stable(p)
        return p

    @staticmethod
    def delay_samples(params):
        """
        Return the delay of ``params`` as a whole number of samples.

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            When ``delay`` is not a whole multiple of ``sample_time``.

        """
        delay, period = params['delay'], params['sample_time']
        ratio = delay / period
        samples = round(ratio)
        if abs(ratio - samples) > DELAY_TOLERANCE:
            below, above = math.floor(ratio) * period, math.ceil(ratio) * period
            raise ParameterError(
                'delay', delay, f'a whole multiple of sample_time ({period:g} s), e.g. '
                f'{below:.6g} or {above:.6g} [s]')
        return int(samples)

    @staticmethod
    def _check_stable(params):
        """Refuse an integrator whose step diverges on the lag at this sample time."""
        name = params['integrator']
        period, tau = params['sample_time'], params['time_constant']
        try:
            limit = ray_limit(make_integrator(name), -1.0 + 0.0j)
        except NotImplementedError:
            return
        if period > limit * tau:
            raise ParameterError(
                'integrator', name,
                f"a method stable on the sensor lag: '{name}' diverges with sample_time "
                f'{period:g} s and time_constant {tau:g} s; it is stable only for '
                f'sample_time <= {limit:.4g} time_constant (here {limit * tau:.4g} s); use '
                'zoh, a smaller sample_time or a larger time_constant')

    def update(self, **values):
        """
        Change parameters at run time; they take effect at the next sample.

        The lag keeps its state across a change of ``gain``,
        ``time_constant`` or ``integrator``.

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            For a value or combination that is not allowed, or a change of a
            read-only parameter (``sample_time``, ``seed``, ``delay``); then
            nothing changes.

        """
        specs = {s.name: s for s in self.parameters}
        for name, value in values.items():
            spec = specs.get(name)
            if spec is not None and spec.read_only and spec.validate(value) != self.params[name]:
                raise ParameterError(name, value, 'read-only at run time (fixed at start)')
        new = self.validate({**self.params, **values})
        rebuild = any(new[k] != self.params[k] for k in ('gain', 'time_constant', 'integrator'))
        self.params = new
        self.fault.start(new['fault'])
        if rebuild:
            self._build_lag()

    def _build_lag(self):
        """Create, replace or drop the lag simulation for the current parameters."""
        p = self.params
        if p['time_constant'] <= 0.0:
            self._lag = None
            return
        model = SensorLag(gain=p['gain'], time_constant=p['time_constant'])
        integrator = make_integrator(p['integrator'])
        if self._lag is None:
            self._lag = Simulation(model, integrator, make_policy('hold'), p['sample_time'])
            if getattr(self, '_xs', None) is not None:
                self._lag.x = np.array([self._xs])
            return
        state = self._lag.x.copy()
        if integrator.name != self._lag.integrator.name:
            self._lag.replace_integrator(integrator)
        self._lag.replace_model(model)
        self._lag.x = state

    # -- sampling ---------------------------------------------------------

    def reset(self):
        """
        Start over: the next sample is the first one.

        The lag restarts in steady state at the next sample, the delay line
        is emptied, the counters are zeroed and the random streams restart
        (the same sequences again when ``seed >= 0``).
        """
        seed = self.params['seed']
        streams = np.random.SeedSequence(seed if seed >= 0 else None).spawn(3)
        self._noise_rng = np.random.default_rng(streams[0])
        self._dropout_rng = np.random.default_rng(streams[1])
        self.fault = SensorFault(np.random.default_rng(streams[2]))
        self.fault.start(self.params['fault'])
        self._line = collections.deque()
        self._xs = None
        if self._lag is not None:
            self._lag.reset()
        self.samples = 0
        self.dropped = 0

    @property
    def delay_in_samples(self):
        """Return the transport delay as a number of samples."""
        return self._delay_samples

    @property
    def lag_output(self):
        """Return the lag's output ``xs`` at the last sample (None before the first)."""
        return self._xs

    def sample(self, x):
        """
        Take one sample of the true value ``x``; return the measurement or None.

        Call it once per ``sample_time`` with the latest true value.

        Returns
        -------
        float or None
            The measurement reported at this sample, or ``None`` when there
            is none: it was lost to dropout (or a ``dropout`` fault), or the
            delay line is still filling (the first ``delay`` samples).

        Raises
        ------
        ValueError
            When ``x`` is not a finite number (the sensor's state is unchanged).

        """
        x = float(x)
        if not math.isfinite(x):
            raise ValueError(f'sensor input {x!r} is not a finite number')
        p = self.params
        self.samples += 1
        noise = float(self._noise_rng.standard_normal())
        lost = float(self._dropout_rng.random()) < p['dropout_probability']

        if self._lag is None:
            xs = p['gain'] * x
        elif self._xs is None:
            xs = p['gain'] * x
            self._lag.x = np.array([xs])
        else:
            self._lag.advance(lambda c: (x,))
            xs = float(self._lag.x[0])
        self._xs = xs

        y = xs + p['bias'] + p['noise_stddev'] * noise
        step = p['quantization']
        if step > 0.0:
            y = step * float(np.floor(y / step + 0.5))
        y = min(max(y, p['min_value']), p['max_value'])

        self._line.append(y)
        if len(self._line) <= self._delay_samples:
            y = None
        else:
            y = self._line.popleft()
            if lost:
                self.dropped += 1
                y = None
        return self.fault.apply(y, p)
