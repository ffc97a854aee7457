"""
Any FMI 2.0 or 3.0 FMU as a plant model, read and run with fmpy.

The model's states, inputs, outputs and parameters come from the FMU's
``modelDescription.xml`` (see ``doc/fmu.md``):

- Model Exchange: the continuous states are the plant's states, named after
  their variables; ``f(t, x, u)`` sets time, states and inputs and returns
  the FMU's derivatives, ``g`` its output variables.  Our integrators step it.
- Co-Simulation: the FMU steps itself (``do_step``, integrator
  ``fmu_cosimulation``); the plant has no states of its own.

Variable names become ROS names by :func:`ros_name`.  Every problem with
the file is a :class:`~dynsim_ros.params.spec.ParameterError` of
``fmu_path``.  fmpy is imported on first use, so the other plants do not
need it.
"""

import ctypes
import math
import os
import re
import shutil
import tempfile
import weakref
import zipfile

from dynsim_ros.models.base import Model
from dynsim_ros.optional import require
from dynsim_ros.params.spec import Param, ParameterError
import numpy as np

#: The parameter that names the FMU file (read-only in a node).
FMU_PATH = Param('fmu_path', '', 'path of the FMU file (.fmu, FMI 2.0 or 3.0) to run as '
                 'the plant', kind='str', read_only=True)

#: Parameter kinds of the FMU variable types exposed as plant parameters (FMI 2.0 and 3.0).
PARAMETER_KINDS = {
    'Real': 'float', 'Integer': 'int', 'Enumeration': 'int', 'Boolean': 'bool',
    'Float64': 'float', 'Float32': 'float', 'Int8': 'int', 'UInt8': 'int', 'Int16': 'int',
    'UInt16': 'int', 'Int32': 'int', 'UInt32': 'int', 'Int64': 'int', 'UInt64': 'int'}

#: The type of a signal variable (input, output, state), by FMI version.
REAL_TYPES = {'2.0': 'Real', '3.0': 'Float64'}

#: The FMU's log messages kept, and shown in a message about a failure.
MESSAGES_KEPT, MESSAGES_SHOWN = 20, 3

#: Name of the integrator that lets a Co-Simulation FMU step itself.
COSIMULATION_INTEGRATOR = 'fmu_cosimulation'


def ros_name(name):
    """
    Return the ROS name of an FMU variable.

    Every run of characters other than ASCII letters and digits becomes one
    ``_``, leading and trailing ``_`` are dropped, and a name that would
    start with a digit gets the prefix ``v``: ``tank.level`` -> ``tank_level``,
    ``pipe[2].flow`` -> ``pipe_2_flow``, ``2nd`` -> ``v2nd``.  Returns ``''``
    for a name with no letter or digit.
    """
    text = re.sub(r'[^A-Za-z0-9]+', '_', name).strip('_')
    return 'v' + text if text[:1].isdigit() else text


def _bad(path, allowed):
    """Return the ParameterError of an FMU that cannot be used."""
    return ParameterError('fmu_path', path, allowed)


def _number(text, default=None):
    """Return a model-description number (a string or None) as a float."""
    return default if text is None else float(text)


class _Names:
    """The ROS names an FMU's variables take, each once; refuses a name that clashes."""

    def __init__(self, path, real_type):
        self.path, self.real_type, self.taken = path, real_type, {}

    def claim(self, variable):
        """Return the variable's ROS name, refusing an empty, clashing or reserved one."""
        name = ros_name(variable.name)
        if not name:
            raise _bad(self.path, 'an FMU whose variable names have letters or digits '
                       f"('{variable.name}' has none)")
        other = self.taken.setdefault(name, variable)
        if other is not variable:
            raise _bad(self.path, 'an FMU whose variables map to distinct ROS names: '
                       f"'{other.name}' and '{variable.name}' both map to '{name}'")
        if name == FMU_PATH.name:
            raise _bad(self.path, f"an FMU without a variable named '{name}' (the plant "
                       'parameter that names the file)')
        return name

    def real(self, variable, role):
        """Return ``(name, value reference)`` of a scalar real signal, refusing others."""
        if variable.type != self.real_type:
            raise _bad(self.path, f'an FMU whose {role}s are {self.real_type}: {role} '
                       f"'{variable.name}' is {variable.type}")
        if getattr(variable, 'dimensions', None):
            raise _bad(self.path, f'an FMU whose {role}s are scalars: {role} '
                       f"'{variable.name}' is an array")
        return self.claim(variable), variable.valueReference


class FMUDescription:
    """
    What the plant needs to know of one FMU file, read once per file version.

    Attributes
    ----------
    path : str
        The file as given.
    interface : str
        ``ModelExchange`` or ``CoSimulation``.
    states, inputs, outputs : tuple of (str, int)
        ROS name and value reference of each state, input and output.
    derivatives : tuple of int
        Value references of the state derivatives, in state order.
    parameters : tuple of Param
        The FMU's parameters as plant parameters.
    parameter_refs : dict
        ROS name -> (FMU type, value reference) of each parameter.
    units : dict
        ROS name -> unit of each signal that has one.
    input_ranges : dict
        ROS name -> (low, high) of each input.
    start_time, stop_time : float
        The DefaultExperiment's times [s] (``stop_time`` None when unset).

    """

    def __init__(self, path):
        self.path = path
        md = _read(path)
        self.md = md
        self._read_interface(md)
        names = _Names(path, REAL_TYPES[md.fmiVersion])
        self.units = {}
        self.input_ranges = {}
        states, derivatives = [], []
        if self.interface == 'ModelExchange':
            for unknown in md.derivatives:
                state = unknown.variable.derivative
                states.append(names.real(state, 'state'))
                derivatives.append(unknown.variable.valueReference)
                self._unit(states[-1][0], state)
        self.states, self.derivatives = tuple(states), tuple(derivatives)
        self._read_variables(md, names)
        self._unzipped = None

    def _read_interface(self, md):
        """Take the FMI version, the interface and the default experiment; refuse the rest."""
        path = self.path
        if md.fmiVersion not in REAL_TYPES:
            raise _bad(path, f'an FMI 2.0 or 3.0 FMU (this one is FMI {md.fmiVersion}, '
                       'not supported)')
        self.version = md.fmiVersion
        if md.modelExchange is not None:
            self.interface, self.identifier = 'ModelExchange', md.modelExchange.modelIdentifier
        elif md.coSimulation is not None:
            self.interface, self.identifier = 'CoSimulation', md.coSimulation.modelIdentifier
        else:
            raise _bad(path, 'an FMU with a ModelExchange or CoSimulation interface')
        me = self.interface == 'ModelExchange'
        if me and md.numberOfEventIndicators:
            raise _bad(path, f'an FMU without event indicators: this one has '
                       f'{md.numberOfEventIndicators}, and events are not supported yet '
                       '(they would be integrated across)')
        self.directional = me and _provides_directional_derivatives(path, md)
        experiment = md.defaultExperiment
        self.start_time = _number(experiment and experiment.startTime, 0.0)
        stop = _number(experiment and experiment.stopTime)
        self.stop_time = None if stop is None else stop - self.start_time

    def _read_variables(self, md, names):
        """Take the inputs (with their ranges), the outputs and the scalar parameters."""
        inputs, outputs, parameters, refs = [], [], [], {}
        for variable in md.modelVariables:
            if variable.causality == 'input':
                inputs.append(names.real(variable, 'input'))
                name = inputs[-1][0]
                self._unit(name, variable)
                self.input_ranges[name] = (
                    _number(_attribute(variable, 'min'), -math.inf),
                    _number(_attribute(variable, 'max'), math.inf))
            elif variable.causality == 'output':
                outputs.append(names.real(variable, 'output'))
                self._unit(outputs[-1][0], variable)
            elif (variable.causality == 'parameter' and variable.type in PARAMETER_KINDS
                  and not getattr(variable, 'dimensions', None)):
                name = names.claim(variable)
                parameters.append(self._parameter(name, variable))
                refs[name] = (variable.type, variable.valueReference)
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)
        self.parameters, self.parameter_refs = tuple(parameters), refs

    def _unit(self, name, variable):
        """Record the unit of a signal, if it has one."""
        unit = _attribute(variable, 'unit')
        if unit:
            self.units[name] = unit

    @staticmethod
    def _parameter(name, variable):
        """Return the plant parameter of an FMU parameter variable."""
        kind = PARAMETER_KINDS[variable.type]
        start = variable.start
        if kind == 'bool':
            default = str(start).lower() in ('true', '1')
        elif kind == 'int':
            default = int(float(start or 0))
        else:
            default = float(start or 0.0)
        low, high = _attribute(variable, 'min'), _attribute(variable, 'max')
        what = variable.description or f"FMU parameter '{variable.name}'"
        tunable = variable.variability == 'tunable'
        return Param(name, default, what, kind=kind, unit=_attribute(variable, 'unit') or '',
                     minimum=None if low is None or kind == 'bool' else float(low),
                     maximum=None if high is None or kind == 'bool' else float(high),
                     read_only=not tunable)

    def unzipped(self):
        """Return the directory the FMU is extracted to (once), checking its binary."""
        if self._unzipped is None:
            import fmpy
            folder = fmpy.platform_tuple if self.version == '3.0' else fmpy.platform
            binary = f'binaries/{folder}/{self.identifier}{fmpy.sharedLibraryExtension}'
            with zipfile.ZipFile(self.path) as archive:
                names = archive.namelist()
            if binary not in names:
                platforms = sorted({n.split('/')[1] for n in names
                                    if n.startswith('binaries/') and n.count('/') >= 2})
                raise _bad(self.path, f'an FMU with a binary for this platform ({binary}); '
                           f"this one has binaries for: {', '.join(platforms) or 'none'}")
            directory = tempfile.mkdtemp(prefix='dynsim_fmu_')
            weakref.finalize(self, shutil.rmtree, directory, True)
            try:
                fmpy.extract(self.path, directory)
            except Exception as err:  # noqa: B902 - fmpy raises plain Exceptions
                raise _bad(self.path, f'an FMU that can be extracted ({err})') from None
            self._unzipped = directory
        return self._unzipped


def _provides_directional_derivatives(path, md):
    """Return whether the Model-Exchange interface gives directional derivatives."""
    if md.fmiVersion == '2.0':
        return bool(md.modelExchange.providesDirectionalDerivative)
    # fmpy does not read the FMI 3.0 attribute (plural); read it here.
    from xml.etree import ElementTree
    with zipfile.ZipFile(path) as archive:
        root = ElementTree.fromstring(archive.read('modelDescription.xml'))
    element = root.find('ModelExchange')
    return element is not None and element.get(
        'providesDirectionalDerivatives', 'false') in ('true', '1')


def _attribute(variable, name):
    """Return a variable's attribute, else that of its declared type, else None."""
    value = getattr(variable, name, None)
    declared = getattr(variable, 'declaredType', None)
    if value in (None, '') and declared is not None:
        value = getattr(declared, name, None)
    return value or None


def _read(path):
    """Return fmpy's model description of the file at ``path``, or raise."""
    if not isinstance(path, str) or not path:
        raise _bad(path, 'the path of an FMU file (.fmu)')
    if not os.path.isfile(path):
        raise _bad(path, 'the path of an FMU file (.fmu); there is no such file')
    require('fmpy', 'an FMU plant (fmu_plant, plant: fmu)')
    from fmpy import read_model_description
    try:
        return read_model_description(path)
    except zipfile.BadZipFile:
        raise _bad(path, 'an FMU file (a ZIP archive); this file is not one') from None
    except Exception as err:  # noqa: B902 - fmpy raises plain Exceptions
        text = ' '.join(str(err).split())
        raise _bad(path, f'an FMU with a readable modelDescription.xml ({text})') from None


_CACHE = {}


def describe(path):
    """Return the :class:`FMUDescription` of ``path`` (cached while the file is unchanged)."""
    try:
        stat = os.stat(path)
        key = (os.path.realpath(path), stat.st_mtime_ns, stat.st_size)
    except (OSError, TypeError, ValueError):
        return FMUDescription(path)  # raises the message for a missing path
    if key not in _CACHE:
        _CACHE[key] = FMUDescription(path)
    return _CACHE[key]


def _doubles(n):
    """Return a ctypes array of ``n`` doubles."""
    return (ctypes.c_double * n)()


def _refs(refs):
    """Return a ctypes array of value references."""
    return (ctypes.c_uint * len(refs))(*refs)


def _keep(messages, text):
    """Keep one FMU log message (the last ``MESSAGES_KEPT``)."""
    messages.append(' '.join(text.decode('utf-8', 'replace').split()))
    del messages[:-MESSAGES_KEPT]


def _quietly(*calls):
    """Make each call, ignoring failures (the finaliser of an instance)."""
    for call in calls:
        try:
            call()
        except Exception:  # noqa: B902 - best effort at exit
            pass


class _Fmi2:
    """
    An FMI 2.0 instance with the calls the plant makes, given its buffers.

    The calls of every frame go straight to fmpy's checked C functions (no
    lists converted); a failed call raises fmpy's exception.
    """

    def __init__(self, desc, cosimulation, messages):
        from fmpy.fmi2 import FMU2Model, FMU2Slave
        kind = FMU2Slave if cosimulation else FMU2Model
        self.fmu = kind(guid=desc.md.guid, unzipDirectory=desc.unzipped(),
                        modelIdentifier=desc.identifier, instanceName='dynsim_ros')
        self.callbacks = self._callbacks(messages)

    @staticmethod
    def _callbacks(messages):
        """Return callbacks whose logger keeps the messages (fmpy's proxy formats them)."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda component, instance, status, category, text: _keep(messages, text))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(callbacks))
        except (ImportError, OSError, AttributeError):
            pass  # no proxy for this platform: messages arrive unformatted
        return callbacks

    def instantiate(self):
        self.fmu.instantiate(callbacks=self.callbacks)
        self.c = self.fmu.component

    def initialise(self, start, set_parameters):
        self.fmu.setupExperiment(startTime=start)
        set_parameters()
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def discrete_states(self):
        needed, terminate, _, _, timed, when = self.fmu.newDiscreteStates()
        return needed, terminate, timed, when

    def set_parameter(self, kind, ref, value):
        if kind == 'Real':
            self.fmu.setReal([ref], [value])
        elif kind == 'Boolean':
            self.fmu.setBoolean([ref], [value])
        else:
            self.fmu.setInteger([ref], [value])

    def enter_continuous_time_mode(self):
        self.fmu.enterContinuousTimeMode()

    def get_states(self, buf, n):
        self.fmu.fmi2GetContinuousStates(self.c, buf, n)

    def set_time(self, t):
        self.fmu.fmi2SetTime(self.c, t)

    def set_states(self, buf, n):
        self.fmu.fmi2SetContinuousStates(self.c, buf, n)

    def get_derivatives(self, buf, n):
        self.fmu.fmi2GetDerivatives(self.c, buf, n)

    def set_reals(self, refs, n, buf):
        self.fmu.fmi2SetReal(self.c, refs, n, buf)

    def get_reals(self, refs, n, buf):
        self.fmu.fmi2GetReal(self.c, refs, n, buf)

    def completed_step(self):
        return self.fmu.completedIntegratorStep()

    def do_step(self, t, h):
        self.fmu.doStep(t, h)
        return False, False

    def reset(self):
        self.fmu.reset()

    def directional(self, unknowns, knowns, seed):
        return self.fmu.getDirectionalDerivative(unknowns, knowns, seed)

    def free(self):
        _quietly(self.fmu.terminate, self.fmu.freeInstance)


class _Fmi3(_Fmi2):
    """An FMI 3.0 instance with the calls the plant makes (see :class:`_Fmi2`)."""

    def __init__(self, desc, cosimulation, messages):
        from fmpy.fmi3 import FMU3Model, FMU3Slave
        kind = FMU3Slave if cosimulation else FMU3Model
        self.fmu = kind(guid=desc.md.guid, unzipDirectory=desc.unzipped(),
                        modelIdentifier=desc.identifier, instanceName='dynsim_ros')
        self.logger = lambda environment, status, category, text: _keep(messages, text)

    def instantiate(self):
        self.fmu.instantiate(logMessage=self.logger)
        self.c = self.fmu.component

    def initialise(self, start, set_parameters):
        set_parameters()
        self.fmu.enterInitializationMode(startTime=start)
        self.fmu.exitInitializationMode()

    def discrete_states(self):
        needed, terminate, _, _, timed, when = self.fmu.updateDiscreteStates()
        return needed, terminate, timed, when

    def set_parameter(self, kind, ref, value):
        setter = {'Enumeration': 'Int64'}.get(kind, kind)
        getattr(self.fmu, 'set' + setter)([ref], [value])

    def get_states(self, buf, n):
        self.fmu.fmi3GetContinuousStates(self.c, buf, n)

    def set_time(self, t):
        self.fmu.fmi3SetTime(self.c, t)

    def set_states(self, buf, n):
        self.fmu.fmi3SetContinuousStates(self.c, buf, n)

    def get_derivatives(self, buf, n):
        self.fmu.fmi3GetContinuousStateDerivatives(self.c, buf, n)

    def set_reals(self, refs, n, buf):
        self.fmu.fmi3SetFloat64(self.c, refs, n, buf, n)

    def get_reals(self, refs, n, buf):
        self.fmu.fmi3GetFloat64(self.c, refs, n, buf, n)

    def do_step(self, t, h):
        event, terminate, _, _ = self.fmu.doStep(t, h)
        return event, terminate


#: The instance class of each FMI version.
APIS = {'2.0': _Fmi2, '3.0': _Fmi3}


class FMUModel(Model):
    """
    A plant defined by an FMU file (parameter ``fmu_path``).

    The parameters besides ``fmu_path`` are the FMU's; see
    :meth:`parameter_specs`.  Building the model instantiates and
    initialises the FMU, so a failure there is a ParameterError at once.
    """

    name = 'fmu'
    parameters = (FMU_PATH,)

    @classmethod
    def parameter_specs(cls, values=None):
        """Return ``fmu_path`` and, once it is given, the FMU's parameters."""
        path = (values or {}).get(FMU_PATH.name, FMU_PATH.default)
        if path == FMU_PATH.default:
            return cls.parameters
        return cls.parameters + describe(FMU_PATH.validate(path)).parameters

    @classmethod
    def setting_defaults(cls, values=None):
        """Return ``integrator: fmu_cosimulation`` for a Co-Simulation FMU, else nothing."""
        path = (values or {}).get(FMU_PATH.name, FMU_PATH.default)
        if path != FMU_PATH.default and describe(FMU_PATH.validate(path)).interface == \
                'CoSimulation':
            return {'integrator': COSIMULATION_INTEGRATOR}
        return {}

    def configure(self):
        """Read the FMU, instantiate and initialise it with the parameter values."""
        path = self.params[FMU_PATH.name]
        desc = describe(path)
        self.description = desc
        self.cosimulation = desc.interface == 'CoSimulation'
        self.state_names = tuple(n for n, _ in desc.states)
        self.input_names = tuple(n for n, _ in desc.inputs)
        self.output_names = tuple(n for n, _ in desc.outputs)
        self.units = dict(desc.units)
        self.input_ranges = dict(desc.input_ranges)
        self.stop_time = desc.stop_time
        self._nx, self._nu, self._ny = (len(self.state_names), len(self.input_names),
                                        len(self.output_names))
        self._x_refs = _refs([r for _, r in desc.states])
        self._u_refs = _refs([r for _, r in desc.inputs])
        self._y_refs = _refs([r for _, r in desc.outputs])
        self._dx_refs = _refs(desc.derivatives)
        self._x_buf, self._dx_buf = _doubles(self._nx), _doubles(self._nx)
        self._u_buf, self._y_buf = _doubles(self._nu), _doubles(self._ny)
        self._fmu = self._instantiate()
        self._x0 = self._initialise()
        self._fresh = True

    def _instantiate(self):
        """Load the binary and instantiate the FMU."""
        desc = self.description
        self._messages = []
        try:
            api = APIS[desc.version](desc, self.cosimulation, self._messages)
        except ParameterError:
            raise
        except Exception as err:  # noqa: B902 - fmpy raises plain Exceptions
            raise _bad(desc.path, f'an FMU whose binary loads ({_one_line(err)})') from None
        try:
            api.instantiate()
        except Exception:  # noqa: B902 - fmpy raises plain Exceptions
            call = 'fmi2Instantiate' if desc.version == '2.0' else (
                'fmi3InstantiateCoSimulation' if self.cosimulation
                else 'fmi3InstantiateModelExchange')
            raise _bad(desc.path, f'an FMU that instantiates; {call} failed'
                       + self._said()) from None
        weakref.finalize(self, api.free)
        return api

    def _initialise(self):
        """Set the parameters, initialise, and return the initial state."""
        desc, fmu = self.description, self._fmu
        try:
            fmu.initialise(desc.start_time,
                           lambda: self._set_parameters(fmu, desc.parameter_refs))
            if self.cosimulation:
                return np.zeros(0)
            while True:
                needed, terminate, timed, when = fmu.discrete_states()
                if terminate:
                    raise _bad(desc.path, 'an FMU that does not ask to terminate at its start')
                if timed:
                    raise _bad(desc.path, f'an FMU without time events: this one has one at '
                               f't = {when:g} s, and events are not supported yet')
                if not needed:
                    break
            fmu.enter_continuous_time_mode()
            fmu.get_states(self._x_buf, self._nx)
        except ParameterError:
            raise
        except Exception as err:  # noqa: B902 - fmpy raises plain Exceptions
            values = ', '.join(f'{n} = {self.params[n]!r}' for n in desc.parameter_refs)
            raise _bad(desc.path, 'an FMU that initialises with its parameters ('
                       f'{values or "none"}); {_one_line(err)}{self._said()}') from None
        return np.array(self._x_buf[:], dtype=float)

    def _set_parameters(self, fmu, names):
        """Set the FMU parameters ``names`` to this model's values."""
        refs = self.description.parameter_refs
        for name in names:
            kind, ref = refs[name]
            fmu.set_parameter(kind, ref, self.params[name])

    def succeed(self, previous):
        """
        Take over from ``previous`` at a run-time change of parameters.

        Model Exchange: this instance, initialised with the new values (the
        host holds the state).  Co-Simulation: the FMU's state is inside the
        running instance, so the changed (tunable) values are set on it and
        ``previous`` goes on with them.
        """
        if (not self.cosimulation or not isinstance(previous, FMUModel)
                or previous.description is not self.description):
            return self
        changed = [n for n in self.description.parameter_refs
                   if self.params[n] != previous.params[n]]
        previous._call(self._set_parameters, previous._fmu, changed)
        previous.params = dict(self.params)
        return previous

    def summary(self):
        """Return which FMU runs and how, for the start-up line."""
        desc = self.description
        text = (f"FMU '{desc.md.modelName}' (FMI {desc.version}, "
                f'{"Co-Simulation" if self.cosimulation else "Model Exchange"}) from '
                f'{desc.path}')
        if self.cosimulation:
            text += (': it steps itself with its own solver, one doStep of the step per '
                     'frame, inputs held over the frame')
        if self.stop_time is not None:
            text += f'; it stops at t = {self.stop_time:g} s'
        return text

    def _set(self, t, x, u):
        """Set time, states and inputs of a Model-Exchange instance (inputs only for CS)."""
        fmu = self._fmu
        if not self.cosimulation:
            fmu.set_time(self.description.start_time + float(t))
            if self._nx:
                self._x_buf[:] = [float(v) for v in x]
                fmu.set_states(self._x_buf, self._nx)
        self._set_inputs(u)

    def _set_inputs(self, u):
        """Set the input variables."""
        if self._nu:
            self._u_buf[:] = [float(v) for v in u]
            self._fmu.set_reals(self._u_refs, self._nu, self._u_buf)

    def f(self, t, x, u):
        """Return the FMU's state derivatives at ``(t, x, u)``."""
        if self.cosimulation:
            return np.zeros(0)
        self._call(self._set, t, x, u)
        self._call(self._fmu.get_derivatives, self._dx_buf, self._nx)
        return np.array(self._dx_buf[:], dtype=float)

    def g(self, t, x, u):
        """Return the FMU's outputs at ``(t, x, u)``."""
        self._call(self._set, t, x, u)
        if self._ny:
            self._call(self._fmu.get_reals, self._y_refs, self._ny, self._y_buf)
        return np.array(self._y_buf[:], dtype=float)

    def do_step(self, t, h, u):
        """Co-Simulation: let the FMU step from ``t`` to ``t + h`` with inputs ``u`` held."""
        self._fresh = False
        self._call(self._set_inputs, u)
        event, terminate = self._call(self._fmu.do_step,
                                      self.description.start_time + float(t), float(h))
        if event or terminate:
            raise ValueError('the FMU asks to ' + (
                'terminate the simulation' if terminate else
                'handle an event, which is not supported yet'))
        return np.zeros(0)

    def _said(self):
        """Return what the FMU logged last (for a message), or ``''``."""
        said = self._messages[-MESSAGES_SHOWN:]
        self._messages.clear()
        return '; the FMU says: ' + ' / '.join(said) if said else ''

    def _call(self, function, *args):
        """Call into the FMU; a failed FMI call is a ValueError saying which."""
        try:
            return function(*args)
        except ValueError:
            raise
        except Exception as err:  # noqa: B902 - fmpy raises plain Exceptions
            raise ValueError(f'the FMU failed: {_one_line(err)}{self._said()}') from None

    def initial_state(self):
        """Return the initial state (Co-Simulation: reset and re-initialise the FMU first)."""
        if self.cosimulation and not self._fresh:
            self._call(self._fmu.reset)
            self._initialise()
            self._fresh = True
        return self._x0.copy()

    def constrain(self, x):
        """Tell a Model-Exchange FMU that a step is complete; refuse a step event."""
        if not self.cosimulation and self._nx:
            fmu = self._fmu
            self._x_buf[:] = [float(v) for v in x]
            self._call(fmu.set_states, self._x_buf, self._nx)
            event, terminate = self._call(fmu.completed_step)
            if event or terminate:
                raise ValueError('the FMU asks to ' + (
                    'terminate the simulation' if terminate else
                    'enter event mode (a step event), which is not supported yet'))
        return x

    def linearize(self, x=None, u=None, t=0.0):
        """
        Return ``(A, B)`` from the FMU's directional derivatives where it has them.

        Otherwise central differences (the base class); a Co-Simulation FMU
        has no states, so empty matrices.
        """
        if self.cosimulation:
            return np.zeros((0, 0)), np.zeros((0, self._nu))
        if not self._nx:
            return np.zeros((0, 0)), np.zeros((0, self._nu))
        if not self.description.directional:
            return super().linearize(x, u, t)
        x = self._x0 if x is None else np.asarray(x, float)
        u = np.zeros(self._nu) if u is None else np.asarray(u, float)
        self._call(self._set, t, x, u)
        columns = []
        for knowns in (self._x_refs, self._u_refs):
            for j in range(len(knowns)):
                seed = [0.0] * len(knowns)
                seed[j] = 1.0
                columns.append(self._call(self._fmu.directional,
                                          list(self._dx_refs), list(knowns), seed))
        jac = np.array(columns, dtype=float).reshape(-1, self._nx).T
        return jac[:, :self._nx], jac[:, self._nx:]


def _one_line(err):
    """Return an exception's text on one line."""
    return ' '.join(str(err).split()).rstrip('.') or type(err).__name__
