"""
``simulate``: run a plant offline, as fast as possible, and write CSV.

    simulate PLANT [--params-file FILE] [--set NAME=VALUE]... [--integrator NAME]
             [--step-size SECONDS] [--substeps K] [--duration SECONDS]
             [--input NAME=SPEC]... [--input-policy POLICY] [--allow-unstable]
             [--csv FILE] [--plot FILE]

The numbers are those of the plant node (same model, integrator, policy and
stepping code), without ROS.  The CSV has a header ``t``, the state names,
then the output names not already among the states, and one row per frame
from ``t = 0`` to the duration, at full float precision.  A duration that is
not a whole number of steps ends at the last step before it, with a warning
on stderr; one shorter than a step is an error.  ``--substeps K`` integrates
each frame in ``K`` steps of ``step-size / K`` (the plant node's ``substeps``;
the stability check uses that inner step) and still writes one row per frame.

Parameter precedence, lowest first: built-in defaults, the params file (the
block whose node name is the plant's, ``PLANT_plant`` or ``PLANT``, merged
over ``/**``; else its first block), ``--set``, then the dedicated flags.
A bad argument exits with status 2 and one ``simulate: error:`` line.
"""

import dataclasses
import os
import sys

from dynsim_ros.cli.common import one_line, plant_parser
from dynsim_ros.loop.output.plots import plot_format, plot_open_loop
from dynsim_ros.numerics.open_loop import frame_count, input_function, run, whole_frames
from dynsim_ros.numerics.policies import POLICY_NAMES
from dynsim_ros.numerics.signals import FORMS, Signal
from dynsim_ros.optional import require
from dynsim_ros.params.paramfile import load_parameters, parse_set
from dynsim_ros.params.spec import Param
from dynsim_ros.settings import plant as plant_settings
from dynsim_ros.settings.plant_setup import setup_plant
import numpy as np

PROG = 'simulate'

#: The simulated time: a flag only (a plant node runs until stopped).
DURATION = Param('duration', 10.0, 'simulated time', unit='s', minimum=0.0,
                 min_exclusive=True)

#: The plant node settings that ``simulate`` runs with (from a params file,
#: ``--set`` or their flags).
RUN_SETTINGS = ('integrator', 'step_size', 'substeps', 'input_policy', 'allow_unstable')

#: Defaults of the run settings: the plant node's, except the input policy.
DEFAULTS = {**{name: plant_settings.DEFAULTS[name] for name in RUN_SETTINGS},
            'input_policy': 'exact', 'duration': DURATION.default}

#: The other node settings, which a params file may hold and which mean
#: nothing offline: checked as the node checks them (``failsafe_inputs``
#: against the inputs' ranges too), then without effect; ``use_sim_time``
#: and ``qos_overrides.*`` are ignored.
IGNORED = tuple(name for name in plant_settings.DEFAULTS if name not in RUN_SETTINGS) \
    + plant_settings.ROS_PARAMETERS


def _settings(plant, values):
    """Return the specs of the run settings: the node's, the policy with ``exact`` too."""
    node = {spec.name: spec for spec in plant_settings.node_parameters(plant, values)}
    specs = {name: node[name] for name in RUN_SETTINGS}
    specs['input_policy'] = dataclasses.replace(
        specs['input_policy'], default=DEFAULTS['input_policy'], choices=POLICY_NAMES)
    return specs


def build_parser():
    """Return the argument parser of ``simulate``."""
    parser = plant_parser(
        PROG, 'Simulate a dynsim_ros plant offline and write CSV.',
        params_help='ROS 2 parameters YAML (the block of node PLANT_plant or PLANT, else the '
                    'first); node settings integrator, step_size, input_policy and '
                    'allow_unstable in it are defaults',
        set_help="override one parameter, VALUE in YAML (e.g. area=2.0, 'a=[-2.0]', "
                 'outflow_model=sqrt); repeatable')
    parser.add_argument('--integrator', metavar='NAME',
                        help=f"integration method (default {DEFAULTS['integrator']})")
    parser.add_argument('--step-size', metavar='SECONDS', type=float,
                        help=f"frame length [s] (default {DEFAULTS['step_size']:g})")
    parser.add_argument('--substeps', metavar='K', type=int,
                        help='integration steps per frame, each of step_size / K; the CSV '
                             f"keeps one row per frame (default {DEFAULTS['substeps']})")
    parser.add_argument('--duration', metavar='SECONDS', type=float,
                        help=f"simulated time [s] (default {DEFAULTS['duration']:g})")
    parser.add_argument('--input', metavar='NAME=SPEC', action='append', default=[],
                        help=f'input signal, SPEC one of {FORMS}; inputs not given are 0; '
                             'repeatable')
    parser.add_argument('--input-policy', metavar='POLICY',
                        help='how stages get inputs: ' + ', '.join(POLICY_NAMES)
                             + f" (default {DEFAULTS['input_policy']})")
    parser.add_argument('--allow-unstable', action='store_true', default=None,
                        help='run even when the step is beyond the stability limit')
    parser.add_argument('--csv', metavar='FILE', help='write the CSV here, not to stdout')
    parser.add_argument('--plot', metavar='FILE',
                        help='also draw every state and output against time, one axis per '
                             'unit (.png, .svg or .pdf)')
    return parser


def resolve_values(plant, params_file, sets, specs, flags):
    """
    Return ``(model_values, settings)`` from a params file, ``--set`` texts and flags.

    Precedence, lowest first: the specs' defaults, the params file (the
    block of node ``PLANT_plant`` or ``PLANT``), ``--set``, then the flags.
    ``specs`` are the settings the command runs with, by name (or a function
    of the values given returning them: a plant's defaults may depend on its
    values), and ``flags`` their flag values (None: not given); every other
    plant node setting given is checked as the node checks it and returned in
    ``settings`` too;
    ``use_sim_time`` and ``qos_overrides.*`` are dropped.  The rest are the
    model's parameters, for the model to judge.

    Raises
    ------
    ValueError
        For a malformed ``--set``, a bad params file or a bad setting.

    """
    values = {}
    if params_file is not None:
        values.update(load_parameters(params_file, (plant_settings.executable(plant), plant)))
    for text in sets:
        name, value = parse_set(text)
        values[name] = value
    if callable(specs):
        specs = specs(values)
    settings = {}
    for name, spec in specs.items():
        value = values.pop(name, spec.default)
        if flags.get(name) is not None:
            value = flags[name]
        settings[name] = spec.validate(value)
    for name in list(values):
        if name in plant_settings.SPECS:
            settings[name] = plant_settings.SPECS[name].validate(values.pop(name))
        elif name in IGNORED or name.startswith('qos_overrides.'):
            del values[name]
    return values, settings


def resolve(args):
    """
    Return ``(plant, model_values, settings)`` from parsed arguments.

    ``settings`` holds the run settings, ``duration`` and the other node
    settings given (checked, see :data:`IGNORED`).

    Raises
    ------
    ValueError
        For a malformed ``--set``, a bad params file or a bad setting.

    """
    flags = {'integrator': args.integrator, 'step_size': args.step_size,
             'substeps': args.substeps,
             'input_policy': args.input_policy, 'allow_unstable': args.allow_unstable}
    values, settings = resolve_values(args.plant, args.params_file, args.set,
                                      lambda given: _settings(args.plant, given), flags)
    settings['duration'] = DURATION.validate(
        DURATION.default if args.duration is None else args.duration)
    return args.plant, values, settings


def parse_inputs(model, texts):
    """
    Return ``{name: Signal}`` from ``--input NAME=SPEC`` texts.

    Raises
    ------
    ValueError
        For a malformed text, an unknown input name or a bad SPEC.

    """
    names = tuple(model.input_names)
    signals = {}
    for text in texts:
        name, sep, spec = text.partition('=')
        name = name.strip()
        if not sep or not name:
            raise ValueError(f'--input {text!r}: expected NAME=SPEC with SPEC one of {FORMS}')
        if name not in names:
            raise ValueError(f"--input {text!r}: unknown input '{name}' for plant "
                             f"'{model.name}'; its inputs: {', '.join(names) or 'none'}")
        try:
            signals[name] = Signal(spec)
        except ValueError as err:
            raise ValueError(f'--input {text!r}: {err}') from None
    return signals


def prepare(args):
    """
    Build and check everything a run needs from parsed arguments.

    The plant is set up by :func:`dynsim_ros.settings.plant_setup.setup_plant`,
    the plant node's recipe, with the input functions as its known input.

    Returns
    -------
    dict
        ``setup`` (the :class:`~dynsim_ros.settings.plant_setup.PlantSetup`,
        which :func:`dynsim_ros.numerics.open_loop.run` steps), ``model``,
        ``integrator``, ``policy`` (name), ``step_size``, ``substeps``,
        ``duration``, ``inputs`` (name -> Signal) and ``warnings`` (texts).

    Raises
    ------
    ValueError
        For any bad argument (ParameterError, PolicyError, IntegratorError,
        StabilityError and ParamFileError are all ValueErrors).

    """
    plant, values, settings = resolve(args)
    signals = {}

    def inputs(model):
        """Parse ``--input`` for the model built; return its input function."""
        signals.update(parse_inputs(model, args.input))
        return input_function(model, signals)

    duration = settings.pop('duration')
    setup = setup_plant(plant, {**values, **settings}, inputs=inputs)
    step = setup.step_size
    warnings = []
    frames = frame_count(duration, step)
    if not whole_frames(duration, step)[1]:
        warnings.append(
            f'duration {duration:g} s is not a whole number of {step:g} s steps; the run '
            f'ends at the last step before it, t = {frames * step:.10g} s')
    if setup.warning:
        warnings.append(setup.warning)
    stop = setup.model.stop_time
    if stop is not None and whole_frames(stop, step)[0] < frames:
        warnings.append(f"the model stops at its stop time, t = {stop:g} s (an FMU's "
                        'DefaultExperiment stopTime): the run ends there, before the '
                        f'duration {duration:g} s')
    return {'setup': setup, 'model': setup.model, 'integrator': setup.integrator,
            'policy': settings['input_policy'], 'step_size': step, 'duration': duration,
            'inputs': signals, 'warnings': warnings, 'substeps': setup.substeps}


def csv_lines(model, times, states, outputs):
    """Yield the CSV lines: the header, then one line per frame."""
    states_set = set(model.state_names)
    extra = [i for i, name in enumerate(model.output_names) if name not in states_set]
    yield ','.join(['t', *model.state_names, *(model.output_names[i] for i in extra)]) + '\n'
    table = np.column_stack([times, states, outputs[:, extra]]).tolist()
    for row in table:
        yield ','.join(repr(float(v)) for v in row) + '\n'


def _write(lines, path):
    """Write ``lines`` to ``path``, or to stdout when ``path`` is None."""
    if path is None:
        sys.stdout.writelines(lines)
        sys.stdout.flush()
        return
    try:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.writelines(lines)
    except OSError as err:
        raise ValueError(f"cannot write --csv '{path}': {err.strerror or err}") from None


def _first_nonfinite(times, states):
    """Return the first time at which the state is not finite, or None."""
    bad = ~np.all(np.isfinite(states), axis=1)
    return float(times[np.argmax(bad)]) if bad.any() else None


def main(argv=None):
    """Run ``simulate``; return the exit status (0, or 2 for a bad argument)."""
    args = build_parser().parse_args(argv)
    try:
        if args.plot:
            plot_format(args.plot)
            require('matplotlib', 'simulate --plot')
        job = prepare(args)
        for warning in job['warnings']:
            print(f'{PROG}: warning: {one_line(warning)}', file=sys.stderr)
        times, states, outputs = run(job['setup'], job['duration'])
        stop = _first_nonfinite(times, states)
        if stop is not None:
            print(f'{PROG}: warning: the state is not finite from t = {stop:g} s on '
                  '(an unstable plant, or a step beyond the stability limit)', file=sys.stderr)
        _write(csv_lines(job['model'], times, states, outputs), args.csv)
        if args.plot:
            plot_open_loop(args.plot, job['model'], times, states, outputs,
                           title=f"{args.plant}: {job['integrator'].name}, "
                                 f"step {job['step_size']:g} s, input policy {job['policy']}")
    except ValueError as err:
        print(f'{PROG}: error: {one_line(err)}', file=sys.stderr)
        return 2
    except ArithmeticError as err:
        print(f'{PROG}: error: the simulation failed: {one_line(err)}', file=sys.stderr)
        return 1
    except BrokenPipeError:
        # The reader went away (e.g. ``| head``): stop quietly, and keep the
        # interpreter's final flush of stdout from failing again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
