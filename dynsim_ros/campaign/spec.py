"""
Campaign files: one scenario over a distribution of plants, sensors and faults (ROS-free).

:func:`load_campaign` reads a campaign file (YAML, schema in
``doc/campaign.md``), checks every key and every run's values, and returns
a :class:`Campaign`.  A run is numbered ``0 .. total - 1``; its values
(:meth:`Campaign.values`) depend on nothing but the file, its ``seed`` and
the run index: run ``i`` is draw ``i // G`` at grid point ``i % G`` (``G``
the product of the ``grid`` sizes, the last grid key varying fastest), and
each key's random value in draw ``d`` comes from its own generator, seeded
by ``(seed, d, the key's name)``, so it does not change with the worker
count, the order the runs are done in, or the other keys of the file.
:meth:`Campaign.overrides` is a run's ROS 2 parameters file (as
``loop --params-file`` takes it).
"""

from dataclasses import dataclass, field
import math
import pathlib
import zlib

from dynsim_ros.loop.scenario import fault_schedule
from dynsim_ros.loop.scenario import is_scenario_file, load, LOOP_BLOCK, node_names, \
    node_specs, ScenarioError
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime.diagnostics import CONTROLLER, PLANT, SENSOR, SIGNAL
from dynsim_ros.settings import plant as plant_settings
import numpy as np
import yaml

#: The keys of a campaign file, with what each takes.
CAMPAIGN_KEYS = {
    'scenario': 'a shipped scenario name or a scenario file path (relative to the '
                'campaign file)',
    'mode': 'offline | lockstep',
    'controller_command': "lockstep only: the command that starts the user's controller "
                          'node, as loop --controller-command',
    'runs': 'the number of draws, a whole number >= 1',
    'seed': 'a whole number >= 0 (default 0)',
    'duration': "seconds judged after the step, > 0 (default: the scenario's)",
    'vary': 'a mapping ROLE.PARAMETER: DRAW',
    'faults': 'a mapping LABEL: scheduled fault (node, input, fault, params, start, end)',
}

#: Keys a campaign file must have.
REQUIRED_KEYS = ('scenario', 'runs')

#: How the runs are run.
MODES = ('offline', 'lockstep')

#: Roles whose node parameters ``vary`` may set.
ROLES = (PLANT, SENSOR, CONTROLLER, SIGNAL)

#: The draws of a ``vary`` key or a fault value, with what each takes.
DRAWS = {
    'uniform': '[LOW, HIGH] with LOW < HIGH',
    'normal': '[MEAN, STANDARD_DEVIATION] with STANDARD_DEVIATION > 0',
    'loguniform': '[LOW, HIGH] with 0 < LOW < HIGH',
    'integers': '[LOW, HIGH], whole numbers with LOW <= HIGH (both included)',
    'list': '[VALUE, ...]: one value per draw, cycling',
    'grid': '[VALUE, ...]: every value with every draw',
    'scale': "{DRAW}: a factor on the scenario's value (a number or a list of numbers)",
}

#: Draws that take two numbers.
RANDOM_DRAWS = ('uniform', 'normal', 'loguniform', 'integers')


class CampaignError(ValueError):
    """A campaign file that cannot be run; the message names the key and what is allowed."""


def _bad(key, value, allowed):
    """Return the CampaignError of one key."""
    return CampaignError(f"'{key}' = {value!r} is not allowed: {allowed}")


def _is_number(value):
    """Return whether ``value`` is a finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _is_scalar(value):
    """Return whether ``value`` is a number, a string or a bool."""
    return isinstance(value, (str, bool)) or _is_number(value)


@dataclass(frozen=True)
class Draw:
    """
    How one key's value is drawn.

    Attributes
    ----------
    kind : str
        One of :data:`DRAWS`.
    args : tuple
        Its numbers or values; for ``scale`` empty.
    inner : Draw or None
        The factor's draw of a ``scale``.

    """

    kind: str
    args: tuple = ()
    inner: object = None

    @property
    def grid_size(self):
        """Return the number of grid points (1 unless a ``grid``)."""
        if self.kind == 'scale':
            return self.inner.grid_size
        return len(self.args) if self.kind == 'grid' else 1

    def sample(self, seed, key, draw, point):
        """
        Return the value of ``key`` in draw ``draw`` at grid point ``point``.

        A random draw's generator is seeded by ``(seed, draw, crc32(key))``
        alone.
        """
        kind, args = self.kind, self.args
        if kind == 'scale':
            return self.inner.sample(seed, key, draw, point)
        if kind == 'list':
            return args[draw % len(args)]
        if kind == 'grid':
            return args[point]
        rng = np.random.default_rng(np.random.SeedSequence(
            seed, spawn_key=(draw, zlib.crc32(key.encode()))))
        low, high = args
        if kind == 'uniform':
            return float(rng.uniform(low, high))
        if kind == 'normal':
            return float(rng.normal(low, high))
        if kind == 'loguniform':
            return float(math.exp(rng.uniform(math.log(low), math.log(high))))
        return int(rng.integers(low, high, endpoint=True))


def parse_draw(key, value, scale=True):
    """
    Return the :class:`Draw` of a one-key mapping ``{KIND: ARGS}``.

    Raises
    ------
    CampaignError
        For an unknown kind or arguments it does not take.

    """
    kinds = [k for k in DRAWS if scale or k != 'scale']
    if not isinstance(value, dict) or len(value) != 1 or next(iter(value)) not in kinds:
        raise _bad(key, value, 'a draw, one of ' + ', '.join(
            f'{{{k}: {DRAWS[k]}}}' for k in kinds))
    kind, args = next(iter(value.items()))
    where = f'{key}.{kind}'
    if kind == 'scale':
        inner = parse_draw(where, args, scale=False)
        return Draw('scale', (), inner)
    if kind in RANDOM_DRAWS:
        whole = kind == 'integers'
        if not isinstance(args, list) or len(args) != 2 or not all(
                _is_number(a) and (not whole or isinstance(a, int)) for a in args):
            raise _bad(where, args, DRAWS[kind])
        low, high = args
        ok = {'uniform': low < high, 'normal': high > 0, 'loguniform': 0 < low < high,
              'integers': low <= high}[kind]
        if not ok:
            raise _bad(where, args, DRAWS[kind])
        return Draw(kind, (low, high))
    if not isinstance(args, list) or not args or not all(_is_scalar(a) for a in args) \
            or len({type(a) if not _is_number(a) else float for a in args}) != 1:
        raise _bad(where, args, DRAWS[kind] + ', numbers, strings or booleans (one kind)')
    return Draw(kind, tuple(args))


@dataclass
class Campaign:
    """
    A loaded campaign file.

    Attributes
    ----------
    path : str
        The campaign file.
    scenario : str
        The shipped scenario's name, or the scenario file's absolute path.
    scenario_text : str or None
        The scenario file's text (sent to workers on other hosts), None for a name.
    mode : str
        ``offline`` or ``lockstep``.
    controller_command : str
        The user's controller command ('' for our controller node).
    runs, seed : int
        Draws and seed.
    duration : float or None
        Seconds judged after the step, None for the scenario's.
    vary : dict
        ``ROLE.PARAMETER`` -> :class:`Draw`, in file order.
    faults : dict
        Label -> ``{key: constant or Draw}`` with ``params.<name>`` keys flat.
    namespace : str
        The scenario's namespace.
    nodes : dict
        Role -> node name.
    base : dict
        ``ROLE.PARAMETER`` -> the scenario's value, for the ``scale`` keys.
    inputs : tuple of str
        The plant's inputs.
    command_input : str
        The scenario's command input.
    spec : dict
        The scenario's requirements (``spec.*`` without the prefix) and limits.
    output : tuple of (str, str)
        The controlled output and its unit, for figures.

    """

    path: str
    scenario: str
    scenario_text: str
    mode: str
    controller_command: str
    runs: int
    seed: int
    duration: float
    vary: dict = field(default_factory=dict)
    faults: dict = field(default_factory=dict)
    namespace: str = ''
    nodes: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)
    inputs: tuple = ()
    command_input: str = ''
    spec: dict = field(default_factory=dict)
    output: tuple = ('', '')

    @property
    def name(self):
        """Return the campaign's name: its file's stem."""
        return pathlib.Path(self.path).stem

    @property
    def external(self):
        """Return whether the controller is the user's node (``controller_command``)."""
        return bool(self.controller_command.strip())

    def draws(self):
        """Return ``[(column, Draw)]`` of every drawn value, ``vary`` then faults."""
        out = list(self.vary.items())
        for label, entry in self.faults.items():
            out += [(f'faults.{label}.{key}', value) for key, value in entry.items()
                    if isinstance(value, Draw)]
        return out

    @property
    def columns(self):
        """Return the varied keys as written in the file (the table's columns after ``run``)."""
        return [key for key, _ in self.draws()]

    def _grid(self):
        """Return ``[(column, size)]`` of the grid keys, in file order."""
        return [(key, d.grid_size) for key, d in self.draws() if d.grid_size > 1]

    @property
    def grid_size(self):
        """Return the number of grid points each draw is run at."""
        return int(np.prod([size for _, size in self._grid()], dtype=int))

    @property
    def total(self):
        """Return the number of runs: ``runs`` times the grid size."""
        return self.runs * self.grid_size

    def values(self, index):
        """Return ``{column: value}`` of run ``index`` (a ``scale`` key: its factor)."""
        draw, point = divmod(int(index), self.grid_size)
        points = {}
        for key, size in reversed(self._grid()):
            point, points[key] = divmod(point, size)
        return {key: d.sample(self.seed, key, draw, points.get(key))
                for key, d in self.draws()}

    def node_values(self, index):
        """Return ``{role: {parameter: value}}`` of run ``index`` (``scale`` applied)."""
        values = self.values(index)
        out = {}
        for key, d in self.vary.items():
            role, name = key.split('.', 1)
            value = values[key]
            if d.kind == 'scale':
                base = self.base[key]
                value = [float(b) * value for b in base] if isinstance(base, (list, tuple)) \
                    else float(base) * value
            out.setdefault(role, {})[name] = value
        return out

    def fault_settings(self, index):
        """Return run ``index``'s faults as ``dynsim_loop`` settings ``faults.<label>.<key>``."""
        values = self.values(index)
        out = {}
        for label, entry in self.faults.items():
            for key, value in entry.items():
                column = f'faults.{label}.{key}'
                out[column] = values[column] if isinstance(value, Draw) else value
        return out

    def overrides(self, index):
        """
        Return run ``index``'s parameters file as a mapping (``yaml.safe_dump`` it).

        A block per node (``<namespace>/<node>``) with its varied parameters
        (the user's controller's are in :meth:`controller_argv` instead) and a
        ``dynsim_loop`` block with the faults.
        """
        blocks = {}
        for role, params in self.node_values(index).items():
            if role == CONTROLLER and self.external:
                continue
            blocks[f'{self.namespace}/{self.nodes[role]}'] = {'ros__parameters': params}
        faults = {}
        for key, value in self.fault_settings(index).items():
            _, label, rest = key.split('.', 2)
            entry = faults.setdefault(label, {})
            if rest.startswith('params.'):
                entry.setdefault('params', {})[rest[len('params.'):]] = value
            else:
                entry[rest] = value
        if faults:
            blocks[LOOP_BLOCK] = {'ros__parameters': {'faults': faults}}
        return blocks

    def controller_command_of(self, index):
        """Return run ``index``'s controller command (its ``controller.*`` values as ``-p``)."""
        params = self.node_values(index).get(CONTROLLER, {}) if self.external else {}
        if not params:
            return self.controller_command
        return self.controller_command + ' --ros-args' + ''.join(
            f' -p {name}:={_ros_text(value)}' for name, value in params.items())


def _ros_text(value):
    """Return a value as a ``-p NAME:=VALUE`` text that reads back as the same value."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _read(path):
    """Return the campaign file's top-level mapping, or raise a CampaignError."""
    try:
        text = pathlib.Path(path).read_text()
    except OSError as err:
        raise CampaignError(f'cannot read the campaign file: {err.strerror}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' (line {mark.line + 1})' if mark is not None else ''
        problem = getattr(err, 'problem', None) or 'not YAML'
        raise CampaignError(f'not a YAML file{where}: {problem}') from None
    if not isinstance(data, dict):
        raise CampaignError('the file is not a mapping of KEY: VALUE; keys: '
                            + ', '.join(CAMPAIGN_KEYS))
    return data


def _whole(key, value, minimum):
    """Return ``value`` as an int >= ``minimum``, or raise."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _bad(key, value, CAMPAIGN_KEYS[key])
    return value


def load_campaign(path, check_runs=True):
    """
    Load and check a campaign file.

    Parameters
    ----------
    path : str or pathlib.Path
        The campaign file.
    check_runs : bool
        Check every run's values against what their node allows, and build
        run 0 as ``loop`` would (so a bad value stops the campaign before it
        starts).

    Raises
    ------
    CampaignError
        For an unreadable file, an unknown or missing key, a value a key does
        not take, or a run whose values a node would refuse; one line naming
        the key and what is allowed.

    """
    path = pathlib.Path(path)
    data = _read(path)
    for key, value in data.items():
        if key not in CAMPAIGN_KEYS:
            raise _bad(key, value, 'not a campaign key; keys: ' + ', '.join(CAMPAIGN_KEYS))
    for key in REQUIRED_KEYS:
        if key not in data:
            raise CampaignError(f"the key '{key}' is missing: {CAMPAIGN_KEYS[key]}")
    scenario_arg = data['scenario']
    if not isinstance(scenario_arg, str) or not scenario_arg.strip():
        raise _bad('scenario', scenario_arg, CAMPAIGN_KEYS['scenario'])
    text = None
    if is_scenario_file(scenario_arg):
        scenario_path = (path.resolve().parent / scenario_arg).resolve()
        scenario_arg = str(scenario_path)
        try:
            text = scenario_path.read_text()
        except OSError:
            raise _bad('scenario', data['scenario'], 'a scenario file that exists '
                       f'(looked for {scenario_path})') from None
    mode = data.get('mode', MODES[0])
    if mode not in MODES:
        raise _bad('mode', mode, 'one of ' + ', '.join(MODES))
    command = data.get('controller_command', '')
    if command is None:
        command = ''
    if not isinstance(command, str):
        raise _bad('controller_command', command, 'a command line (text)')
    if command.strip() and mode != 'lockstep':
        raise _bad('controller_command', command, "lockstep only: with mode 'offline' the "
                   "scenario's own controller runs (leave it '')")
    duration = data.get('duration')
    if duration is not None and (not _is_number(duration) or duration <= 0):
        raise _bad('duration', duration, CAMPAIGN_KEYS['duration'])
    try:
        scenario = load(scenario_arg, (), duration)
    except ScenarioError as err:
        raise CampaignError(f'scenario: {err}') from None
    campaign = Campaign(
        path=str(path), scenario=scenario_arg, scenario_text=text, mode=mode,
        controller_command=command, runs=_whole('runs', data['runs'], 1),
        seed=_whole('seed', data.get('seed', 0), 0),
        duration=None if duration is None else float(duration),
        namespace=scenario.namespace,
        nodes=dict(node_names(scenario.plant, scenario.disturbance_input)),
        inputs=tuple(scenario.inputs), command_input=scenario.command_input,
        spec=dict(scenario.spec), output=(scenario.controlled_output,
                                          scenario.unit(scenario.controlled_output)))
    campaign.vary, specs = _vary(data.get('vary'), scenario, campaign)
    campaign.faults = _faults(data.get('faults'))
    if check_runs:
        check(campaign, specs)
        _check_first_run(campaign)
    return campaign


def _vary(vary, scenario, campaign):
    """Return the ``vary`` draws and the spec of each key's parameter (None: the user's)."""
    if vary is None:
        return {}, {}
    if not isinstance(vary, dict):
        raise _bad('vary', vary, CAMPAIGN_KEYS['vary'])
    roles = [role for role in ROLES if role in campaign.nodes]
    draws, specs = {}, {}
    for key, value in vary.items():
        where = f'vary.{key}'
        role, _, name = str(key).partition('.')
        if role not in roles or not name:
            raise _bad(where, value, 'a key ROLE.PARAMETER with ROLE one of '
                       + ', '.join(roles))
        draw = parse_draw(where, value)
        if role == CONTROLLER and campaign.external:
            if draw.kind == 'scale':
                raise _bad(where, value, 'a draw of the value itself: the controller is the '
                           "user's node (controller_command), whose values are not known")
            specs[key] = None
            draws[key] = draw
            continue
        own = {p.name: p for p in node_specs(role, scenario.params[role], scenario.plant)}
        if role == PLANT:
            own.update({p.name: p for p in plant_settings.fault_parameters(
                scenario.plant_model())})
        if name not in own:
            raise _bad(where, value, f'a parameter of the {role} node: '
                       + ', '.join(sorted(own)))
        if draw.kind == 'scale':
            base = scenario.params[role].get(name, own[name].default)
            numbers = base if isinstance(base, (list, tuple)) else [base]
            if not numbers or not all(_is_number(b) for b in numbers):
                raise _bad(where, value, f'scale takes a parameter whose value is a number or '
                           f'a list of numbers; {name} is {base!r}')
            campaign.base[key] = list(base) if isinstance(base, (list, tuple)) else base
        specs[key] = own[name]
        draws[key] = draw
    return draws, specs


def _faults(faults):
    """Return the faults' keys, ``params.<name>`` flat, each a constant or a Draw."""
    if faults is None:
        return {}
    if not isinstance(faults, dict):
        raise _bad('faults', faults, CAMPAIGN_KEYS['faults'])
    out = {}
    for label, entry in faults.items():
        where = f'faults.{label}'
        if not isinstance(entry, dict):
            raise _bad(where, entry, 'a mapping of ' + ', '.join(fault_schedule.FAULT_KEYS))
        keys = {}
        for key, value in entry.items():
            if key not in fault_schedule.FAULT_KEYS:
                raise _bad(f'{where}.{key}', value, 'one of '
                           + ', '.join(fault_schedule.FAULT_KEYS))
            if key == 'params':
                if not isinstance(value, dict):
                    raise _bad(f'{where}.params', value, 'a mapping NAME: VALUE or DRAW')
                items = [(f'params.{name}', v) for name, v in value.items()]
            else:
                items = [(key, value)]
            for name, v in items:
                keys[name] = parse_draw(f'{where}.{name}', v, scale=False) \
                    if isinstance(v, dict) else v
        out[str(label)] = keys
    return out


def _column_of(name):
    """Return the campaign key of a ``dynsim_loop.faults...`` parameter name."""
    prefix = LOOP_BLOCK + '.'
    return name[len(prefix):] if name.startswith(prefix) else name


def check(campaign, specs):
    """
    Check every run's values against what their node takes.

    Raises
    ------
    CampaignError
        Naming the key, the run and its value, and what the parameter allows.

    """
    drawn = {key for key, _ in campaign.draws()}
    for index in range(campaign.total):
        values = campaign.values(index)
        for role, params in campaign.node_values(index).items():
            for name, value in params.items():
                key = f'{role}.{name}'
                spec = specs.get(key)
                try:
                    if spec is not None:
                        spec.validate(value)
                except ParameterError as err:
                    raise _bad(f'vary.{key}', values[key], f'run {index} gives {name} = '
                               f'{value!r}; {err.allowed}') from None
        try:
            fault_schedule.parse(campaign.fault_settings(index), campaign.inputs,
                                 campaign.command_input)
        except ParameterError as err:
            column = _column_of(err.name)
            run = f'run {index} gives it; ' if column in drawn else ''
            raise _bad(column, err.value, run + err.allowed) from None


def _check_first_run(campaign):
    """Load run 0 as ``loop`` will and build its objects; raise a CampaignError if refused."""
    import tempfile
    from dynsim_ros.loop import offline
    with tempfile.TemporaryDirectory(prefix='dynsim_campaign_') as tmp:
        params = write_overrides(campaign, 0, tmp)
        try:
            offline.check(load(campaign.scenario, (params,), campaign.duration))
        except (ScenarioError, ValueError) as err:
            raise CampaignError(f'run 0 cannot run: {err}') from None


def write_overrides(campaign, index, directory):
    """Write run ``index``'s parameters file into ``directory``; return its path."""
    path = pathlib.Path(directory) / f'run_{index}.yaml'
    path.write_text(yaml.safe_dump(campaign.overrides(index), sort_keys=False))
    return str(path)
