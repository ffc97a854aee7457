"""
``simulate``: run a plant offline, as fast as possible, and write CSV.

    simulate PLANT [--params-file FILE] [--set NAME=VALUE]... [--integrator NAME]
             [--step-size SECONDS] [--duration SECONDS] [--input NAME=SPEC]...
             [--input-policy POLICY] [--allow-unstable] [--csv FILE]

The numbers are those of the plant node (same model, integrator, policy and
stepping code), without ROS.  The CSV has a header ``t``, the state names,
then the output names not already among the states, and one row per frame
from ``t = 0`` to the duration, at full float precision.  A duration that is
not a whole number of steps ends at the last step before it, with a warning
on stderr; one shorter than a step is an error.

Parameter precedence, lowest first: built-in defaults, the params file (the
block whose node name is the plant's, ``PLANT_plant`` or ``PLANT``, merged
over ``/**``; else its first block), ``--set``, then the dedicated flags.
A bad argument exits with status 2 and one ``simulate: error:`` line.
"""

import argparse
import os
import sys

from dynsim_ros.numerics.open_loop import frame_count, input_function, run, whole_frames
from dynsim_ros.numerics.policies import make_policy, POLICY_NAMES
from dynsim_ros.numerics.signals import FORMS, Signal
from dynsim_ros.settings.paramfile import load_parameters, parse_set
from dynsim_ros.settings.params import Param
import numpy as np

PROG = 'simulate'
PLANTS = ('tank', 'two_tank', 'table', 'aircraft_pitch', 'lti')

#: Defaults of the run settings (the plant node's, except the policy).
DEFAULTS = {'integrator': 'rk4', 'step_size': 0.01, 'input_policy': 'exact',
            'allow_unstable': False, 'duration': 10.0}

#: Node parameters a params file may hold that mean nothing offline (and
#: ``qos_overrides.*``); they are accepted and ignored.
IGNORED = ('publish_every', 'input_timeout', 'failsafe_inputs', 'max_catch_up_frames',
           'diagnostics_period', 'use_sim_time')


def _settings():
    """Return the specs of the run settings that a params file or ``--set`` may give."""
    from dynsim_ros.numerics.integrators import INTEGRATORS
    return {spec.name: spec for spec in (
        Param('integrator', DEFAULTS['integrator'], 'integration method', kind='str',
              choices=tuple(INTEGRATORS)),
        Param('step_size', DEFAULTS['step_size'], 'frame length', unit='s',
              minimum=0.0, min_exclusive=True),
        Param('input_policy', DEFAULTS['input_policy'], 'input policy', kind='str',
              choices=POLICY_NAMES),
        Param('allow_unstable', DEFAULTS['allow_unstable'],
              'run even if the step is beyond the stability limit', kind='bool'),
    )}


#: The simulated time: a flag only (a plant node runs until stopped).
DURATION = Param('duration', DEFAULTS['duration'], 'simulated time', unit='s',
                 minimum=0.0, min_exclusive=True)


class _Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one ``simulate: error:`` line, like the rest."""

    def error(self, message):
        """Print one error line (pointing at ``--help``) and exit with status 2."""
        self.exit(2, f'{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n')


def build_parser():
    """Return the argument parser of ``simulate``."""
    parser = _Parser(
        prog=PROG, description='Simulate a dynsim_ros plant offline and write CSV.',
        epilog='Exit status: 0 on success, 2 for a bad argument (one error line).')
    parser.add_argument('plant', metavar='PLANT', choices=PLANTS,
                        help='one of ' + ', '.join(PLANTS))
    parser.add_argument('--params-file', metavar='FILE',
                        help='ROS 2 parameters YAML (the block of node PLANT_plant or '
                             'PLANT, else the first); node settings integrator, step_size, '
                             'input_policy and allow_unstable in it are defaults')
    parser.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                        help='override one parameter, VALUE in YAML (e.g. area=2.0, '
                             "'a=[-2.0]', outflow_model=sqrt); repeatable")
    parser.add_argument('--integrator', metavar='NAME',
                        help=f"integration method (default {DEFAULTS['integrator']})")
    parser.add_argument('--step-size', metavar='SECONDS', type=float,
                        help=f"frame length [s] (default {DEFAULTS['step_size']:g})")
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
    return parser


def _one_line(text):
    """Return ``text`` on one line."""
    return ' '.join(str(text).split())


def resolve(args):
    """
    Return ``(plant, model_values, settings)`` from parsed arguments.

    Raises
    ------
    ValueError
        For a malformed ``--set``, a bad params file or a bad setting.

    """
    values = {}
    if args.params_file is not None:
        values.update(load_parameters(args.params_file, (f'{args.plant}_plant', args.plant)))
    for text in args.set:
        name, value = parse_set(text)
        values[name] = value
    specs = _settings()
    flags = {'integrator': args.integrator, 'step_size': args.step_size,
             'input_policy': args.input_policy, 'allow_unstable': args.allow_unstable}
    settings = {}
    for name, spec in specs.items():
        value = values.pop(name, spec.default)
        if flags[name] is not None:
            value = flags[name]
        settings[name] = spec.validate(value)
    settings['duration'] = DURATION.validate(
        DURATION.default if args.duration is None else args.duration)
    for name in list(values):
        if name in IGNORED or name.startswith('qos_overrides.'):
            del values[name]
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

    Returns
    -------
    dict
        ``model``, ``integrator``, ``policy`` (name), ``step_size``,
        ``duration``, ``inputs`` (name -> Signal) and ``warnings`` (texts).

    Raises
    ------
    ValueError
        For any bad argument (ParameterError, PolicyError, IntegratorError,
        StabilityError and ParamFileError are all ValueErrors).

    """
    from dynsim_ros.numerics.integrators import make_integrator
    from dynsim_ros.numerics.integrators.stability import check_step, format_steps
    from dynsim_ros.models import make_model
    plant, values, settings = resolve(args)
    model = make_model(plant, values)
    inputs = parse_inputs(model, args.input)
    u0 = input_function(model, inputs)(0.0)
    integrator = make_integrator(settings['integrator'])
    integrator.check(model)
    policy = settings['input_policy']
    if policy != 'exact':
        make_policy(policy).check(integrator)
    # A nonlinear plant is judged about its start: initial state, inputs at t = 0.
    report = check_step(model, integrator, settings['step_size'],
                        allow_unstable=settings['allow_unstable'], u=u0)
    warnings = []
    frames = frame_count(settings['duration'], settings['step_size'])
    if not whole_frames(settings['duration'], settings['step_size'])[1]:
        warnings.append(
            f"duration {settings['duration']:g} s is not a whole number of "
            f"{settings['step_size']:g} s steps; the run ends at the last step before it, "
            f"t = {frames * settings['step_size']:.10g} s")
    if not report.stable:
        step, limit = format_steps(report.step_size, report.max_step)
        warnings.append(
            f"step_size {step} s is unstable for '{integrator.name}' on "
            f"'{model.name}' (the largest stable step is {limit} s); "
            'running anyway as allow_unstable is set')
    return {'model': model, 'integrator': integrator, 'policy': policy,
            'step_size': settings['step_size'], 'duration': settings['duration'],
            'inputs': inputs, 'warnings': warnings}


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
        job = prepare(args)
        for warning in job['warnings']:
            print(f'{PROG}: warning: {_one_line(warning)}', file=sys.stderr)
        times, states, outputs = run(job['model'], job['integrator'], job['policy'],
                                     job['step_size'], job['duration'], job['inputs'])
        stop = _first_nonfinite(times, states)
        if stop is not None:
            print(f'{PROG}: warning: the state is not finite from t = {stop:g} s on '
                  '(an unstable plant, or a step beyond the stability limit)', file=sys.stderr)
        _write(csv_lines(job['model'], times, states, outputs), args.csv)
    except ValueError as err:
        print(f'{PROG}: error: {_one_line(err)}', file=sys.stderr)
        return 2
    except ArithmeticError as err:
        print(f'{PROG}: error: the simulation failed: {_one_line(err)}', file=sys.stderr)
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
