"""
A closed-loop scenario: which nodes run, how they are wired, what is judged.

:func:`load_scenario` reads ``config/scenario_<name>.yaml`` (one ROS 2
parameters file: a block per node keyed ``/<name>/<node>`` and the
runner's ``dynsim_loop`` block) plus extra parameters files, checks every
key and the wiring, and returns a :class:`Scenario`: the nodes to start,
their namespace and remaps, the step and the requirements.  File format
and rules: ``doc/loop.md``.
"""

from dataclasses import dataclass, field
import math
import pathlib
import re

from dynsim_ros.loop.scenario import fault_schedule
from dynsim_ros.models import make_model, MODELS
from dynsim_ros.numerics.signals import Signal
from dynsim_ros.params.paramfile import matches, ParamFileError, rank, read_blocks
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import CONTROLLER, PLANT, SENSOR, SIGNAL
from dynsim_ros.settings import controller as controller_settings
from dynsim_ros.settings import plant as plant_settings
from dynsim_ros.settings import sensor as sensor_settings
from dynsim_ros.settings import signal_source as signal_settings

#: The scenarios shipped with the package, in the order ``loop all`` runs them.
SCENARIO_NAMES = ('tank', 'table', 'aircraft_pitch', 'two_tank')

#: File name endings that make a ``loop`` argument a scenario file, not a name.
SCENARIO_SUFFIXES = ('.yaml', '.yml')

#: Prefix of a scenario file's stem that is not part of the scenario's name.
SCENARIO_PREFIX = 'scenario_'

#: A scenario name: one ROS name token, since it is the namespace ``/<name>``.
NAME_PATTERN = re.compile(r'[A-Za-z][A-Za-z0-9_]*')

#: Key of the runner's block in a scenario file.
LOOP_BLOCK = 'dynsim_loop'

#: Requirements a scenario may state under ``spec.``, with their meaning.
SPEC_KEYS = {
    'overshoot_max': 'overshoot [%] below this',
    'rise_time_max': 'rise time [s] below this',
    'settling_time_max': 'settling time [s] below this',
    'steady_state_error_max': 'steady-state error [% of the step] below this',
    'command_min': 'every command at or above this',
    'command_max': 'every command at or below this',
    'peak_reduction_min': 'passive peak / controlled peak at or above this',
}

#: Keys of the ``dynsim_loop`` block besides ``spec.*`` and ``faults.*``, with their meaning.
LOOP_KEYS = {
    'description': 'one line for the report',
    'plant': 'the plant model; its node is the executable <plant>_plant, node name <plant>',
    'command_input': 'the plant input the controller drives; remapped onto command',
    'controlled_output': 'the plant state or output the sensor measures (its input is '
                         'remapped onto it) and the metrics judge',
    'disturbance_input': 'a plant input driven by the signal node (remapped from signal): '
                         'the scenario is then a disturbance-rejection test',
    'duration': 'seconds recorded and judged after the step [s]',
    'settling_threshold': 'half-width of the settling band, a fraction of the step',
    'base': 'a shipped scenario this one builds on: its file applies first and its '
            'namespace is used',
}

#: Defaults of the optional ``dynsim_loop`` keys; the others are required.
LOOP_DEFAULTS = {'description': '', 'disturbance_input': '', 'settling_threshold': 0.02,
                 'base': ''}

#: Scenarios shipped besides SCENARIO_NAMES, each a base scenario with scheduled faults
#: (``loop NAME`` runs them; ``loop all`` does not).
FAULT_SCENARIO_NAMES = ('aircraft_pitch_elevator_stuck', 'tank_level_sensor_drift')


class ScenarioError(ValueError):
    """A scenario or parameters file that cannot be used; the message says why."""


@dataclass(frozen=True)
class NodeLaunch:
    """
    How one node of a scenario is started.

    Attributes
    ----------
    role : str
        ``plant``, ``sensor``, ``controller`` or ``signal``.
    executable : str
        The console script in ``lib/dynsim_ros``.
    name : str
        The node name (the executable's default; not remapped).
    remaps : tuple of (str, str)
        Topic remappings ``FROM:=TO``.

    """

    role: str
    executable: str
    name: str
    remaps: tuple = ()


@dataclass(frozen=True)
class Step:
    """
    The step a scenario is judged on.

    Attributes
    ----------
    kind : str
        ``setpoint`` (a setpoint step) or ``disturbance`` (a load step).
    topic : str
        Relative topic that carries it (``setpoint`` or the disturbance input).
    initial, final : float
        Values before and after the step.
    time : float
        When it happens, in the profile's time (since the node started) [s].

    """

    kind: str
    topic: str
    initial: float
    final: float
    time: float


@dataclass
class Scenario:
    """
    A loaded scenario (see the module docstring).

    Attributes
    ----------
    name : str
        The scenario's name, also its namespace ``/<name>``.
    files : tuple of str
        The parameters files, the scenario's own first.
    plant : str
        Plant model name.
    command_input, controlled_output : str
        Plant input driven by ``command`` and the judged plant state/output.
    disturbance_input : str or None
        Plant input driven by the signal node, if any.
    duration : float
        Seconds judged after the step.
    settling_threshold : float
        Settling band half-width, a fraction of the step.
    spec : dict
        Requirements by :data:`SPEC_KEYS` name.
    description : str
        One line.
    params : dict
        Each node role's parameters (``plant``, ``sensor``, ``controller`` and,
        with a disturbance, ``signal``) as given in the files.
    units : dict
        SI unit of each plant state, input and output, by name (from the
        plant model, see :meth:`dynsim_ros.models.base.Model.unit`).
    base : str or None
        The base scenario, whose namespace the nodes run in.
    faults : tuple of dynsim_ros.loop.scenario.fault_schedule.ScheduledFault
        The scheduled faults, in start order.
    inputs : tuple of str
        The plant model's inputs.

    """

    name: str
    files: tuple
    plant: str
    command_input: str
    controlled_output: str
    disturbance_input: str
    duration: float
    settling_threshold: float
    spec: dict
    description: str
    params: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    base: str = None
    faults: tuple = ()
    inputs: tuple = ()

    @property
    def namespace(self):
        """Return the scenario's namespace, ``/<name>`` (``/<base>`` with a base)."""
        return '/' + (self.base or self.name)

    def fqn(self, node_name):
        """Return the fully qualified name of a node of the scenario."""
        return f'{self.namespace}/{node_name}'

    @property
    def plant_executable(self):
        """Return the plant node's console script."""
        return plant_settings.executable(self.plant)

    def unit(self, name):
        """Return the SI unit of a plant state, input or output, or ``''`` if none."""
        return self.units.get(name, '')

    def plant_model(self):
        """
        Return a new plant model of the scenario's plant parameters.

        Its names and units may depend on them (an ``lti`` plant's sizes, an
        ``fmu`` plant's file).

        Raises
        ------
        ValueError
            For a model parameter the plant would refuse.

        """
        return make_model(self.plant, plant_settings.model_values(self.plant,
                                                                  self.params[PLANT]))

    def plant_setting(self, key):
        """Return a plant node setting, or its default."""
        return self.params[PLANT].get(key, plant_settings.DEFAULTS[key])

    @property
    def step_size(self):
        """Return the plant's frame period [s]."""
        return float(self.plant_setting('step_size'))

    @property
    def publish_period(self):
        """Return the time between two published plant frames [s]."""
        return self.step_size * int(self.plant_setting('publish_every'))

    def nodes(self):
        """
        Return the scenario's nodes in start order: plant, sensor, controller, signal.

        The node that makes the step (the controller for a setpoint step, the
        signal node for a disturbance) comes last, so that everything else is
        running and connected when its profile's clock starts.
        """
        remaps = {PLANT: (self.command_input, topics.COMMAND),
                  SENSOR: (topics.SENSOR_INPUT, self.controlled_output),
                  SIGNAL: (topics.SIGNAL, self.disturbance_input)}
        nodes = []
        for role, node_name in node_names(self.plant, self.disturbance_input):
            remap = remaps.get(role)
            nodes.append(NodeLaunch(
                role, self.plant_executable if role == PLANT else role, node_name,
                (remap,) if remap and remap[0] != remap[1] else ()))
        return nodes

    @property
    def step(self):
        """
        Return the :class:`Step` the scenario is judged on.

        Raises
        ------
        ScenarioError
            When the profile that makes it is not a ``step:`` SPEC.
        ValueError
            When the profile is not a valid SPEC at all.

        """
        if self.disturbance_input:
            spec, where = self.params[SIGNAL].get('profile', ''), 'signal profile'
            kind, topic = 'disturbance', self.disturbance_input
        else:
            spec = self.params[CONTROLLER].get('setpoint_profile', '')
            where, kind, topic = 'controller setpoint_profile', 'setpoint', 'setpoint'
        signal = Signal(spec)
        if signal.kind != 'step':
            _no_step(self.name, where, spec)
        return Step(kind, topic, *signal.values)

    @property
    def setpoint_profile(self):
        """Return the controller's setpoint as a Signal SPEC of its node time."""
        profile = self.params[CONTROLLER].get('setpoint_profile', '')
        if str(profile).strip():
            return str(profile)
        return f"const:{float(self.params[CONTROLLER].get('initial_setpoint', 0.0))!r}"

    @property
    def setpoint_signal(self):
        """Return the controller's setpoint as a :class:`Signal` of its node time."""
        return Signal(self.setpoint_profile)

    def sample_time(self, role):
        """Return the sample time of a node role [s] (the plant's is its step size)."""
        if role == PLANT:
            return self.step_size
        value = self.params[role].get('sample_time')
        if value is None:
            value = next(p.default for p in node_specs(role, self.params[role], self.plant)
                         if p.name == 'sample_time')
        return float(value)


def _no_step(name, where, spec):
    """Raise the error for a scenario whose profile is not a step."""
    raise ScenarioError(f"scenario '{name}': the {where} {spec!r} is not a step; "
                        'the loop is judged on a step:V0,V1,T_STEP with V0 != V1')


def package_share():
    """
    Return the installed ``share/dynsim_ros`` directory.

    Found through the ament index; without it (a source checkout that is
    not installed) the repository's own directory, which has ``config/``.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return pathlib.Path(get_package_share_directory('dynsim_ros'))
    except (ImportError, LookupError, ValueError):
        return pathlib.Path(__file__).resolve().parents[3]


def config_path(name):
    """Return the path of scenario ``name``'s parameters file."""
    return package_share() / 'config' / f'scenario_{name}.yaml'


def node_parameters(blocks, fqn):
    """
    Return the parameters that the blocks of one file give the node ``fqn``.

    Unlike :func:`dynsim_ros.params.paramfile.select` there is no fallback to the
    first block: a node that no key selects gets nothing, as with rcl.
    """
    chosen = [(key, params) for key, params in blocks
              if key.strip('/') != LOOP_BLOCK and matches(key, fqn)]
    merged = {}
    for _, params in sorted(chosen, key=lambda block: rank(block[0])):
        merged.update(params)
    return merged


def _read(path):
    """Return the blocks of one parameters file, as a ScenarioError if unusable."""
    try:
        return read_blocks(path)
    except ParamFileError as err:
        raise ScenarioError(str(err)) from None


def _check_bare_keys(path, blocks, names, namespace):
    """Refuse a block keyed by a bare node name, which rcl applies in ``/`` only."""
    for key, _ in blocks:
        if key in names:
            raise ScenarioError(
                f"params file '{path}': the key '{key}' selects a node '/{key}' in the root "
                f"namespace only, but the scenario's nodes run in '{namespace}'; write "
                f"'{namespace}/{key}' or '/**/{key}'")


def node_names(plant, disturbance_input=None):
    """
    Return ``[(role, node name)]`` of a scenario's nodes, in start order.

    The plant node is named after its plant; the others after their role
    (which is also their executable's name); the signal node runs only with a
    disturbance input.
    """
    names = [(PLANT, plant), (SENSOR, SENSOR), (CONTROLLER, CONTROLLER)]
    return names + ([(SIGNAL, SIGNAL)] if disturbance_input else [])


def node_specs(role, values, plant):
    """
    Return the parameter specs a node of ``role`` declares for ``values``.

    Raises
    ------
    ScenarioError
        For an unknown plant or controller type, or plant values that decide
        no parameters (an ``fmu`` plant's bad file).

    """
    if role == PLANT:
        try:
            specs = plant_settings.all_parameters(plant, values)
        except ValueError as err:
            raise ScenarioError(f'plant {plant}: {err}') from None
    elif role == SENSOR:
        specs = sensor_settings.all_parameters()
    elif role == CONTROLLER:
        try:
            specs = controller_settings.all_parameters(
                values.get('type', controller_settings.TYPE_PARAMETER.default))
        except ValueError as err:
            raise ScenarioError(f'controller: {err}') from None
    else:
        specs = signal_settings.all_parameters()
    return specs


def _known_keys(role, values, plant):
    """Return the parameter names a node of ``role`` has (for ``values``)."""
    return {p.name for p in node_specs(role, values, plant)}


def _check_node_keys(name, role, node_name, values, plant):
    """Refuse a parameter that the node would not have."""
    known = _known_keys(role, values, plant)
    for key in values:
        if role == PLANT and plant_settings.is_fault_parameter(key):
            continue  # <input>.fault...: checked with the model (offline.build_actuators)
        if key not in known and not key.startswith('qos_overrides.'):
            raise ScenarioError(str(ParameterError(
                key, values[key], f"unknown parameter of node '/{name}/{node_name}'; "
                f"known: {', '.join(sorted(known))}")))


def _check_own_keys(name, namespace, path, blocks, plant, node_names):
    """Refuse a block of the scenario's own file that selects none of its nodes."""
    fqns = [f'{namespace}/{node}' for node in node_names]
    for key, _ in blocks:
        if key.strip('/') == LOOP_BLOCK or key == plant:
            continue
        if not any(matches(key, fqn) for fqn in fqns):
            raise ScenarioError(
                f"scenario file '{path}': the key '{key}' selects no node of the scenario "
                f"'{name}' ({', '.join(fqns)}); the file's name gives the namespace "
                '(scenario_<name>.yaml or <name>.yaml -> /<name>, or the namespace of the '
                f"base), so key the blocks '{namespace}/<node>' or '/**/<node>'")


def _loop_settings(name, per_file):
    """Return the merged ``dynsim_loop`` parameters and check their names."""
    settings = {}
    for blocks in per_file:
        for key, params in blocks:
            if key.strip('/') == LOOP_BLOCK:
                settings.update(params)
    if not settings:
        raise ScenarioError(f"scenario '{name}': no '{LOOP_BLOCK}' block with the runner's "
                            'settings (plant, command_input, controlled_output, duration)')
    for key, value in settings.items():
        if key.startswith('faults.'):
            continue  # checked by fault_schedule.parse
        if key.startswith('spec.'):
            if key[5:] not in SPEC_KEYS:
                raise ScenarioError(str(ParameterError(
                    key, value, 'a known requirement: ' + ', '.join(
                        'spec.' + k for k in SPEC_KEYS))))
        elif key not in LOOP_KEYS:
            raise ScenarioError(str(ParameterError(
                key, value, f"a key of the '{LOOP_BLOCK}' block: " + ', '.join(
                    tuple(LOOP_KEYS) + ('spec.*', 'faults.*')))))
    return settings


def _number(key, value, minimum=0.0):
    """Return ``value`` as a finite float > ``minimum``, or raise a ScenarioError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= minimum:
        raise ScenarioError(str(ParameterError(key, value, f'a finite number > {minimum:g}')))
    return float(value)


def _check_multiple(scenario, role):
    """Refuse a sample time that is not a whole number of plant steps."""
    h = scenario.step_size
    period = scenario.sample_time(role)
    ratio = period / h
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ScenarioError(str(ParameterError(
            f'{role}.sample_time', period,
            f'a whole multiple of the plant step_size ({h:g} s), so that the offline '
            'loop runs the same sample times')))


def is_scenario_file(arg):
    """Return whether a ``loop`` argument is a scenario file (a path), not a name."""
    return str(arg).endswith(SCENARIO_SUFFIXES) or '/' in str(arg)


def scenario_name(path):
    """Return the name (namespace) of a scenario file: its stem without ``scenario_``."""
    stem = pathlib.Path(path).stem
    if stem.startswith(SCENARIO_PREFIX) and len(stem) > len(SCENARIO_PREFIX):
        stem = stem[len(SCENARIO_PREFIX):]
    return stem


def load(arg, params_files=(), duration=None):
    """
    Load a scenario given as a shipped name or as the path of a scenario file.

    A path (:func:`is_scenario_file`) may be anywhere; the scenario's name
    and namespace come from the file name (:func:`scenario_name`).

    Raises
    ------
    ScenarioError
        As :func:`load_scenario`, and for a missing file or a file name that
        is not a ROS name.

    """
    if not is_scenario_file(arg):
        return load_scenario(arg, params_files, duration)
    path = pathlib.Path(arg).resolve()
    if not path.is_file():
        raise ScenarioError(f"scenario file '{arg}' does not exist (or is not a file)")
    name = scenario_name(path)
    if not NAME_PATTERN.fullmatch(name):
        raise ScenarioError(
            f"scenario file '{arg}': the name '{name}' from its file name is its namespace, "
            'so it must be a ROS name: a letter, then letters, digits or _ (rename the file)')
    return load_scenario(name, params_files, duration, path=path)


def load_scenario(name, params_files=(), duration=None, path=None):
    """
    Load a scenario from its parameters file and optional extra files.

    Parameters
    ----------
    name : str
        Scenario name (the namespace), e.g. ``tank``.
    params_files : sequence of str, optional
        Extra ROS 2 parameters files, applied after the scenario's own.
    duration : float, optional
        Seconds judged after the step, instead of the file's ``duration``.
    path : str, optional
        The scenario's own file (default :func:`config_path`).

    Raises
    ------
    ScenarioError
        For an unknown scenario, an unreadable or malformed file, an unknown
        parameter or setting, or settings that do not fit together; the
        message names the file or parameter and what is allowed.

    """
    own = pathlib.Path(path) if path is not None else config_path(name)
    if not own.is_file():
        known = ', '.join(SCENARIO_NAMES + FAULT_SCENARIO_NAMES)
        raise ScenarioError(f"unknown scenario '{name}' (no file {own}); scenarios: {known}")
    files = (str(own),) + tuple(str(p) for p in params_files)
    base = _base(name, own)
    if base is not None:
        files = (str(config_path(base)),) + files
    per_file = [_read(p) for p in files]
    settings = _loop_settings(name, per_file)
    settings.pop('base', None)
    namespace = '/' + (base or name)

    plant = settings.get('plant')
    if plant not in MODELS:
        raise ScenarioError(str(ParameterError(
            f'{LOOP_BLOCK}.plant', plant, 'one of ' + ', '.join(MODELS))))
    disturbance = settings.get('disturbance_input', LOOP_DEFAULTS['disturbance_input']) \
        or None
    roles = node_names(plant, disturbance)
    # The plant node applies a block keyed by its bare name too (for what rcl did
    # not set), so that the plant presets (``tank: ...``) serve in a namespace.
    names = {node_name for _, node_name in roles} - {plant}
    for path_, blocks in zip(files, per_file):
        _check_bare_keys(path_, blocks, names, namespace)
    own_index = 1 if base is not None else 0
    _check_own_keys(name, namespace, files[own_index], per_file[own_index], plant,
                    [n for _, n in roles])
    params = {}
    for role, node_name in roles:
        values = {}
        if role == PLANT:
            for blocks in per_file:
                for key, block in blocks:
                    if key == plant:
                        values.update(block)
        for blocks in per_file:
            values.update(node_parameters(blocks, f'{namespace}/{node_name}'))
        _check_node_keys(name, role, node_name, values, plant)
        params[role] = values

    if duration is not None:
        settings['duration'] = duration
    spec = {k[5:]: v for k, v in settings.items() if k.startswith('spec.')}
    for key, value in spec.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(str(ParameterError('spec.' + key, value, 'a number')))
    scenario = Scenario(
        name=name, files=files, plant=plant,
        command_input=str(settings.get('command_input', '')),
        controlled_output=str(settings.get('controlled_output', '')),
        disturbance_input=disturbance,
        duration=_number('duration', settings.get('duration')),
        settling_threshold=_number('settling_threshold', settings.get(
            'settling_threshold', LOOP_DEFAULTS['settling_threshold'])),
        spec={k: float(v) for k, v in spec.items()},
        description=str(settings.get('description', LOOP_DEFAULTS['description'])),
        params=params, base=base)
    _check_wiring(scenario)
    try:
        scenario.faults = fault_schedule.parse(
            settings, scenario.inputs, scenario.command_input)
    except ParameterError as err:
        raise ScenarioError(f"scenario '{name}': {err}") from None
    return scenario


def _base(name, path):
    """Return the ``base`` scenario named in the runner block of ``path``, or None."""
    base = None
    for key, params in _read(path):
        if key.strip('/') == LOOP_BLOCK:
            base = params.get('base', base)
    if base is None:
        return None
    if base not in SCENARIO_NAMES:
        raise ScenarioError(str(ParameterError(
            f'{LOOP_BLOCK}.base', base, 'one of ' + ', '.join(SCENARIO_NAMES))))
    if base == name:
        raise ScenarioError(str(ParameterError(f'{LOOP_BLOCK}.base', base,
                                               'another scenario than this one')))
    return base


def _check_wiring(scenario):
    """Check the scenario's names against the plant model and its sample times."""
    try:
        model = scenario.plant_model()
    except ValueError as err:
        raise ScenarioError(f'plant {scenario.plant}: {err}') from None
    inputs = tuple(model.input_names)
    scenario.inputs = inputs
    values = tuple(dict.fromkeys(tuple(model.state_names) + tuple(model.output_names)))
    scenario.units = {name: model.unit(name) for name in inputs + values}
    if scenario.command_input not in inputs:
        raise ScenarioError(str(ParameterError(
            f'{LOOP_BLOCK}.command_input', scenario.command_input,
            f"an input of the {scenario.plant} plant: {', '.join(inputs)}")))
    if scenario.controlled_output not in values:
        raise ScenarioError(str(ParameterError(
            f'{LOOP_BLOCK}.controlled_output', scenario.controlled_output,
            f"a state or output of the {scenario.plant} plant: {', '.join(values)}")))
    if scenario.disturbance_input and (scenario.disturbance_input not in inputs
                                       or scenario.disturbance_input
                                       == scenario.command_input):
        raise ScenarioError(str(ParameterError(
            f'{LOOP_BLOCK}.disturbance_input', scenario.disturbance_input,
            f'another input of the {scenario.plant} plant than command_input: '
            + ', '.join(i for i in inputs if i != scenario.command_input))))
    try:
        step = scenario.step
        scenario.setpoint_signal
    except ValueError as err:
        if isinstance(err, ScenarioError):
            raise
        raise ScenarioError(f"scenario '{scenario.name}': {err}") from None
    if step.initial == step.final:
        _no_step(scenario.name, 'step', f'step:{step.initial:g},{step.final:g},{step.time:g}')
    for role, _ in node_names(scenario.plant, scenario.disturbance_input):
        if role != PLANT:
            _check_multiple(scenario, role)
