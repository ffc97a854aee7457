"""
The discrete controller interface: one ``update`` per sample, retunable at run time.

A controller is built from validated parameters (the common ``sample_time``,
``output_min`` and ``output_max`` plus its type's own).  It is called once
per sample with the setpoint and the measurement and returns the command,
which the caller holds until the next sample (a zero-order hold).  Its
parameters can change between samples with :meth:`Controller.retune`; the
internal state is kept, and a PID keeps its command continuous.

The core is ROS-free: the ``controller`` node and the loop runner both drive
the same objects.
"""

import math

from dynsim_ros.params.spec import Param, ParameterError, validate_all

#: The parameters every controller type has.
COMMON_PARAMETERS = (
    Param('sample_time', 0.01, 'Controller sample period (one update per sample)', unit='s',
          minimum=0.0, min_exclusive=True, read_only=True),
    Param('output_min', -1.0e9, 'Lower command limit (default: effectively unlimited)'),
    Param('output_max', 1.0e9, 'Upper command limit (default: effectively unlimited)'),
)


class Controller:
    """
    Base class of every discrete controller.

    Subclasses set ``name`` (the type name) and ``parameters`` (``COMMON_PARAMETERS`` plus
    their own :class:`dynsim_ros.params.spec.Param` specs) and implement
    :meth:`design`, :meth:`reset`, :meth:`_step` and, where the state must
    be adapted to new parameters, :meth:`_retuned`.

    Parameters
    ----------
    **values
        Parameter values by name; missing ones take their defaults.

    Raises
    ------
    dynsim_ros.params.spec.ParameterError
        For an unknown parameter or a value that is not allowed.

    Attributes
    ----------
    params : dict
        The validated parameter values in force.
    saturated : bool
        Whether the last command was clamped to ``output_min``/``output_max``.
    command : float
        The last command returned by :meth:`update` (0 before the first).

    """

    #: The controller's type name (``pid``, ``lead_lag``, ``transfer_function``).
    name = ''
    parameters = COMMON_PARAMETERS

    def __init__(self, **values):
        params = validate_all(self.parameters, values)
        self._design = self._checked_design(params)
        self.params = params
        self.saturated = False
        self.command = 0.0
        self.reset()

    @property
    def type(self):  # noqa: A003 (the controller's type, as the node parameter calls it)
        """Return the type name, the same as :attr:`name`."""
        return self.name

    @property
    def sample_time(self):
        """Return the sample period [s]."""
        return self.params['sample_time']

    @classmethod
    def check(cls, values):
        """
        Validate a complete set of parameter values without building a controller.

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            For an unknown parameter, a bad value or inconsistent values.

        """
        cls._checked_design(validate_all(cls.parameters, values))

    @classmethod
    def _checked_design(cls, params):
        """Check the common limits, then return the type's design for ``params``."""
        if not params['output_min'] < params['output_max']:
            raise ParameterError(
                'output_max', params['output_max'],
                f"a number > output_min = {params['output_min']:g}")
        return cls.design(params)

    @classmethod
    def design(cls, params):
        """
        Return the derived coefficients for validated ``params`` (no side effects).

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            For values that are allowed one by one but not together.

        """
        return None

    def reset(self):
        """Return the controller to its initial state (as just built)."""
        self.saturated = False
        self.command = 0.0

    def update(self, setpoint, measurement):
        """
        Advance one sample and return the command to hold until the next one.

        Parameters
        ----------
        setpoint : float
            The reference value r at this sample.
        measurement : float
            The measured output y at this sample.

        Returns
        -------
        float
            The command u, within ``[output_min, output_max]``.

        """
        command = self._step(float(setpoint), float(measurement))
        self.command = command
        return command

    def _step(self, setpoint, measurement):
        """Compute one sample's command and advance the state (subclass hook)."""
        raise NotImplementedError

    def clamp(self, value):
        """Return ``value`` limited to the output range, and set :attr:`saturated`."""
        low, high = self.params['output_min'], self.params['output_max']
        if math.isnan(value):
            raise FloatingPointError(f'{self.name} controller produced a NaN command')
        clamped = min(max(value, low), high)
        self.saturated = clamped != value
        return clamped

    def retune(self, **values):
        """
        Change parameters between samples, keeping the controller's state.

        The change is all or nothing: when any value is refused, the
        parameters in force stay unchanged.

        Raises
        ------
        dynsim_ros.params.spec.ParameterError
            For an unknown or read-only parameter or a value that is not allowed.

        """
        known = {p.name: p for p in self.parameters}
        for name, value in values.items():
            spec = known.get(name)
            if spec is not None and spec.read_only and spec.validate(value) != self.params[name]:
                raise ParameterError(name, value, 'read-only: fixed when the controller is built')
        params = validate_all(self.parameters, {**self.params, **values})
        design = self._checked_design(params)
        old_params, old_design = self.params, self._design
        self.params, self._design = params, design
        self._retuned(old_params, old_design)

    def _retuned(self, old_params, old_design):
        """Adapt the state after a parameter change (subclass hook; default: keep it)."""
