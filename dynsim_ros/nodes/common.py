"""
What every dynsim_ros node shares: parameters from specs, and ``main()``.

:class:`ParameterBinding` declares a node's ROS parameters from the core's
:class:`dynsim_ros.params.spec.Param` specifications (description, allowed range,
read-only flag), validates every change with the same rule the core uses,
and rejects a bad change with a reason while the old value stays in force.
:func:`run_node` is the console-script ``main()``: a user's mistake at start
(a bad parameter, an unknown name, a params file that cannot be read or
parsed, a malformed ROS argument) is one ``error:`` line and exit status 2;
Ctrl-C and SIGTERM end the node cleanly with status 0.
"""

import os
import re
import sys
import time

from dynsim_ros.nodes import stop as stop_signals
from dynsim_ros.params.paramfile import ParamFileError, read_blocks, read_yaml
from dynsim_ros.params.spec import as_list, ParameterError
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType, SetParametersResult
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

#: Shortest interval between two repeated warnings of one kind [s].
WARN_PERIOD = 5.0

#: Longest time from a stop signal to the start of the teardown [s] (the executor's
#: wait timeout), and the longest wait for callbacks at the teardown.
STOP_LATENCY = 0.1

_ROS_TYPES = {
    'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
    'bool': ParameterType.PARAMETER_BOOL, 'str': ParameterType.PARAMETER_STRING,
    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'str_list': ParameterType.PARAMETER_STRING_ARRAY,
}


class StartupError(Exception):
    """A node cannot start because of its configuration; the message says why."""


def descriptor(spec):
    """
    Return the ROS parameter descriptor for one :class:`Param`.

    Numbers are dynamically typed so that ``area: 1`` in a YAML file is the
    number 1.0 and not a type error; the validation callback enforces the
    kind.  The allowed values are in ``additional_constraints`` and, for
    numbers, in the descriptor's range.
    """
    desc = ParameterDescriptor(
        name=spec.name, type=_ROS_TYPES[spec.kind], description=spec.describe(),
        additional_constraints=spec.allowed(), read_only=spec.read_only, dynamic_typing=True)
    if spec.kind == 'float' and spec.minimum is not None and spec.maximum is not None:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    if spec.kind == 'int' and spec.minimum is not None and spec.maximum is not None:
        desc.integer_range = [IntegerRange(
            from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
    return desc


class ParameterBinding:
    """
    Bind :class:`Param` specs to a node's ROS parameters.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the parameters.
    specs : sequence of Param
        The parameters to declare.
    check : callable, optional
        ``check(values)`` is called with every parameter's value after a
        change would apply; it raises ``ValueError`` (for example a
        :class:`ParameterError`) to reject the change as a whole.
    on_change : callable, optional
        ``on_change(changed)`` is called with the dict of changed values
        once a run-time change has been accepted.

    Raises
    ------
    StartupError
        When a value given at start is not allowed.

    """

    def __init__(self, node, specs, check=None, on_change=None):
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._check = check
        self._on_change = on_change
        self._declaring = True
        self._rejection = None
        self.values = {}
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)
        for spec in specs:
            try:
                param = node.declare_parameter(spec.name, as_list(spec.default), descriptor(spec))
            except InvalidParameterValueException:
                # rclpy checks a descriptor's range before any callback runs.
                raise StartupError(self._rejection or str(ParameterError(
                    spec.name, given_parameters(node).get(spec.name), spec.allowed()))) from None
            self.values[spec.name] = self._coerce(spec, param.value)
        self._declaring = False
        if check is not None:
            try:
                check(dict(self.values))
            except ValueError as err:
                raise StartupError(str(err)) from None

    def __getitem__(self, name):
        """Return the current value of one parameter."""
        return self.values[name]

    @staticmethod
    def _coerce(spec, value):
        """Validate a raw ROS value against ``spec`` (raises ParameterError)."""
        if value is None and spec.kind.endswith('list'):
            value = ()
        return spec.validate(value)

    def _validate(self, params):
        """On-set callback: accept the change only if every value is allowed."""
        changed = {}
        try:
            for param in params:
                spec = self._specs.get(param.name)
                if spec is None:
                    continue
                if spec.read_only and not self._declaring:
                    raise ParameterError(spec.name, param.value, 'read-only at run time')
                changed[param.name] = self._coerce(spec, param.value)
            if not self._declaring and self._check is not None and changed:
                self._check({**self.values, **changed})
        except ValueError as err:
            self._rejection = str(err)
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _applied(self, params):
        """Post-set callback: store accepted values and notify the owner."""
        changed = {p.name: self._coerce(self._specs[p.name], p.value)
                   for p in params if p.name in self._specs}
        if not changed:
            return
        self.values.update(changed)
        if not self._declaring and self._on_change is not None:
            self._on_change(changed)


def given_parameters(node):
    """
    Return ``{name: value}`` of every parameter given to ``node`` at start.

    rcl hands a node every value its command line and parameter files give
    it (and rclpy adds the constructor's ``parameter_overrides``), declared
    or not.  rclpy has no public accessor for them: ``get_parameters`` and
    ``list_parameters`` see declared parameters only, and declaring them all
    (``automatically_declare_parameters_from_overrides``) fails inside the
    ``Node`` constructor on an empty list (``name:=[]``, type NOT_SET), a
    value our list parameters take.  So this is the one place that reads
    rclpy's record of them.
    """
    return {name: param.value for name, param in
            getattr(node, '_parameter_overrides', {}).items()}


def refuse_unknown_overrides(node, what, tolerated=()):
    """
    Raise :class:`StartupError` for a parameter given at start that ``node`` lacks.

    An undeclared parameter given at start (:func:`given_parameters`) would
    be ignored silently, so a typo (``kpp`` for ``kp``) would go unnoticed.
    Call this after declaring every parameter.  ``qos_overrides.*`` and the
    names in ``tolerated`` are accepted.

    Parameters
    ----------
    node : rclpy.node.Node
        The node, with all its parameters declared.
    what : str
        How to name the node in the message, e.g. ``'the tank plant node'``.
    tolerated : iterable of str
        Names that are accepted without being declared.

    """
    tolerated = set(tolerated)
    for name, value in given_parameters(node).items():
        if node.has_parameter(name) or name in tolerated or name.startswith('qos_overrides.'):
            continue
        known = sorted(n for n in node.list_parameters([], 0).names
                       if not n.startswith('qos_overrides.'))
        raise StartupError(str(ParameterError(
            name, value, f"unknown parameter of {what}; known: {', '.join(known)}")))


def params_files(args):
    """Return the ``--params-file`` paths among ROS command-line arguments."""
    paths, ros = [], False
    args = list(args or ())
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg == '--params-file' and i + 1 < len(args):
            paths.append(args[i + 1])
    return paths


def apply_bare_key_files(node, cli_args=None, use_global=True):
    """
    Give ``node`` the parameters of ``--params-file`` blocks keyed by its bare name.

    rcl applies such a block only in the root namespace; the plant node
    applies it in any (doc/plant.md), below the values rcl gave.  The files
    are those of ``cli_args`` and, with ``use_global``, of ``sys.argv``; one
    that cannot be read is left out (rcl has refused it already).

    Raises
    ------
    StartupError
        For a value that is no ROS parameter value.

    """
    if node.get_namespace() == '/':
        return  # rcl applies bare keys itself
    args = (list(sys.argv[1:]) if use_global else []) + list(cli_args or ())
    values = {}
    for path in params_files(args):
        try:
            blocks = read_blocks(path)
        except ParamFileError:
            continue
        values.update(v for key, params in blocks if key == node.get_name()
                      for v in params.items())
    overrides = node._parameter_overrides
    for name, value in values.items():
        if name not in overrides:
            try:
                overrides[name] = Parameter(name, value=as_list(value))
            except TypeError:
                raise StartupError(str(ParameterError(
                    name, value, 'a number, string, boolean or list of them'))) from None


def throttled_log(node, period=WARN_PERIOD):
    """
    Return ``log(level, text, kind=None)`` for a core: ``node``'s logger.

    ``level`` is ``info``, ``warn`` or ``error``; a message with a ``kind``
    is logged at most once per ``period`` [s] of wall time per kind.
    """
    last = {}

    def log(level, text, kind=None):
        if kind is not None:
            now = time.monotonic()
            if now - last.get(kind, -period) < period:
                return
            last[kind] = now
        # One call site per severity: rclpy refuses another severity at the same site.
        if level == 'info':
            node.get_logger().info(text)
        elif level == 'warn':
            node.get_logger().warning(text)
        else:
            node.get_logger().error(text)
    return log


def _file_problem(path):
    """Return why ``path`` is not a readable parameters file (one line), or None."""
    try:
        read_blocks(path)
    except ParamFileError as err:
        return str(err)
    return None


def _unreadable_params_file(args):
    """
    Return why a ``--params-file`` in ``args`` cannot be read as YAML at all, or None.

    Such a file makes ``rclpy.init`` fail (rcl logs an error and raises);
    checking first gives the user one clear line instead.  Only files that
    cannot be opened or are not YAML are refused here: rcl decides on the rest.
    """
    for path in params_files(args):
        try:
            read_yaml(path)
        except ParamFileError as err:
            return str(err)
    return None


def _init_failure(err, args):
    """Return one line saying why ``rclpy.init`` refused the arguments ``args``."""
    if 'params file' in str(err):
        for path in params_files(args):
            problem = _file_problem(path)
            if problem is not None:
                return problem
    text = ' '.join(str(err).split())
    text = re.sub(r',? at /\S+:\d+', '', text)
    return f'invalid ROS arguments: {text}'


def run_node(factory, args=None):
    """
    Run one node until Ctrl-C, SIGTERM or shutdown; the body of ``main()``.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``); raises :class:`StartupError`,
        ``ValueError`` or a ParameterError for a configuration the user must fix.
    args : list of str, optional
        Command-line arguments (default ``sys.argv``).

    Returns
    -------
    int
        0 after a clean stop, 2 when the configuration was refused.

    """
    return run_nodes(lambda made: made.append(factory()), args)


def run_nodes(factory, args=None, executor_class=None):
    """
    Run several nodes on one executor until Ctrl-C, SIGTERM or shutdown.

    SIGINT and SIGTERM only request a stop (:mod:`dynsim_ros.nodes.stop`;
    rclpy's own handlers are off): the executor finishes the callback it is
    in, the loop ends, and the nodes are destroyed and the context shut down
    outside any callback, with further signals ignored.  A signal at any
    moment gives status 0 (:mod:`dynsim_ros.nodes.entry` installs the
    handlers before the heavy imports).

    Parameters
    ----------
    factory : callable
        ``factory(made)`` builds the nodes (after ``rclpy.init``) and appends
        each to the list ``made`` as soon as it exists, so that the ones built
        before a refused configuration are destroyed too; it raises as
        :func:`run_node`'s factory does.
    args : list of str, optional
        Command-line arguments (default ``sys.argv``).
    executor_class : callable
        ``executor_class(nodes)`` returns the executor that spins them all
        (default: a SingleThreadedExecutor).

    Returns
    -------
    int
        0 after a clean stop, 2 when the configuration was refused.

    """
    with stop_signals.handling() as stop:
        return _run_nodes(factory, args, executor_class, stop)


def _run_nodes(factory, args, executor_class, stop):
    """Run the nodes (see :func:`run_nodes`) with the stop handlers ``stop``."""
    prog = os.path.basename(sys.argv[0]) or 'dynsim_ros'
    argv = list(sys.argv if args is None else args)
    problem = _unreadable_params_file(argv)
    if problem is not None:
        stop.ignore()
        print(f'{prog}: error: {problem}', file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as err:
        # rcl refused an argument (a params file it cannot parse, a bad rule).
        stop.ignore()
        print(f'{prog}: error: {_init_failure(err, argv)}', file=sys.stderr)
        return 2
    nodes = []
    status = 0
    executor = None
    try:
        try:
            factory(nodes)
        except (StartupError, ValueError) as err:
            print(f'{prog}: error: {err}', file=sys.stderr)
            status = 2
        if status == 0 and not stop.requested:
            executor = _executor(nodes, executor_class)
            for node in nodes:
                executor.add_node(node)
            # A timeout, so that a stop request ends the loop within it.
            while not stop.requested and rclpy.ok():
                executor.spin_once(timeout_sec=STOP_LATENCY)
    except ExternalShutdownException:
        pass
    finally:
        stop.ignore()
        if executor is not None:
            executor.shutdown(timeout_sec=STOP_LATENCY)
            del executor
        for node in nodes:
            node.destroy_node()
        shutdown(None)
    return status


def _executor(nodes, executor_class):
    """Return the executor that spins ``nodes`` (see :func:`run_nodes`)."""
    if executor_class is not None:
        return executor_class(nodes)
    if nodes and all(getattr(n, 'events_executor_ok', False) for n in nodes):
        # Lockstep nodes wait on no guard condition and no ROS timer: rclpy's
        # events executor serves them without building a wait set per callback.
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def shutdown(context):
    """
    Shut rclpy's ``context`` down (None: the default one) unless it is already.

    rclpy's signal handler shuts a context down from its own thread: it can
    do so between ``try_shutdown``'s check and its call, which then raises
    ``RCLError`` (shutdown already called). That is a clean stop.
    """
    try:
        rclpy.try_shutdown(context=context)
    except RuntimeError:
        if (context or rclpy.get_default_context()).ok():
            raise
