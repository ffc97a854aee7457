"""
``advise``: which integrator and step give a stated accuracy on a plant, and at what cost.

    advise PLANT [--params-file FILE] [--set NAME=VALUE]... [--step-size H]
           [--target-error E] [--input-policy POLICY] [--input-bandwidth HZ] [--csv FILE]

The plant and its settings are read as ``simulate`` reads them; the report
(stdout) judges every integrator with
:func:`dynsim_ros.numerics.advice.advise`, and ``--csv`` writes one row per
integrator.  A bad argument exits with status 2 and one ``advise: error:`` line.
"""

import math
import sys

from dynsim_ros.cli.common import one_line, plant_parser
from dynsim_ros.cli.simulate import resolve_values
from dynsim_ros.numerics.advice import advise, INPUT_BANDWIDTH, TARGET_ERROR
from dynsim_ros.numerics.integrators.root_error import one_of_each_pair
from dynsim_ros.numerics.integrators.stability import format_eigenvalue, plant_eigenvalues
from dynsim_ros.numerics.policies import STREAM_POLICIES
from dynsim_ros.settings import plant as plant_settings
from dynsim_ros.settings.plant_setup import setup_plant

PROG = 'advise'
#: The CSV's columns, in order.
CSV_COLUMNS = ('integrator', 'realtime_compatible', 'max_stable_step', 'error_at_step',
               'target_step', 'evaluations_per_second')
#: The plant node settings ``advise`` judges with (their specs, defaults and bounds).
RUN_SETTINGS = ('step_size', 'input_policy')


def build_parser():
    """Return the argument parser of ``advise``."""
    step = plant_settings.SPECS['step_size']
    policy = plant_settings.SPECS['input_policy']
    parser = plant_parser(
        PROG, 'Advise an integrator and step size for a dynsim_ros plant from the '
        'characteristic-root error of each method.',
        params_help='ROS 2 parameters YAML, read as simulate reads it (the block of node '
                    'PLANT_plant or PLANT); step_size and input_policy in it are defaults, '
                    'failsafe_inputs sets the operating point',
        set_help='override one parameter, VALUE in YAML; repeatable')
    parser.add_argument('--step-size', metavar='H', type=float,
                        help=f'step to judge [s] (default {step.default:g}, the plant '
                             "node's)")
    parser.add_argument('--target-error', metavar='E', type=float,
                        help=f'largest |e_lambda| allowed (default {TARGET_ERROR.default:g})')
    parser.add_argument('--input-policy', metavar='POLICY',
                        help='input policy of the real-time run: ' + ', '.join(STREAM_POLICIES)
                             + f' (default {policy.default})')
    parser.add_argument('--input-bandwidth', metavar='HZ', type=float,
                        help='highest input frequency [Hz]: judge the input error there '
                             'and size the step for it too')
    parser.add_argument('--csv', metavar='FILE', help='write one CSV row per integrator here')
    return parser


def prepare(args):
    """
    Return ``(setup, settings)``: the plant set up as the node sets it up, and the settings.

    The plant goes through :func:`dynsim_ros.settings.plant_setup.setup_plant`;
    its own integrator does not matter here (every method is judged), so it
    is ``euler``, which every policy serves, and an unstable step is allowed.

    Raises
    ------
    ValueError
        For a malformed ``--set``, a bad params file, a bad setting or parameter.

    """
    specs = {name: plant_settings.SPECS[name] for name in RUN_SETTINGS}
    flags = {'step_size': args.step_size, 'input_policy': args.input_policy}
    values, settings = resolve_values(args.plant, args.params_file, args.set, specs, flags)
    settings['target_error'] = TARGET_ERROR.validate(
        TARGET_ERROR.default if args.target_error is None else args.target_error)
    settings['input_bandwidth'] = INPUT_BANDWIDTH.validate(
        INPUT_BANDWIDTH.default if args.input_bandwidth is None else args.input_bandwidth)
    node = {name: settings[name] for name in plant_settings.SPECS if name in settings}
    setup = setup_plant(args.plant, {**values, **node, 'integrator': 'euler',
                                     'allow_unstable': True})
    return setup, settings


def number(value, digits=4):
    """Return a number as text: ``-`` for None, ``inf``, else ``digits`` significant digits."""
    if value is None:
        return '-'
    if math.isinf(value):
        return 'inf'
    return f'{value:.{digits}g}'


def _table(header, rows):
    """Return lines of a left-aligned text table."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    return ['  '.join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip()
            for row in [header, *rows]]


def _vector(names, values):
    """Return ``name=value`` pairs of a vector."""
    return ', '.join(f'{n}={v:.6g}' for n, v in zip(names, values)) or 'none'


def report_lines(model, advice, x, u):
    """Return the text report of ``advice`` on ``model`` about the operating point ``(x, u)``."""
    lines = []
    if model.linear:
        lines.append(f"plant '{model.name}' (linear): eigenvalues of A [1/s]")
    else:
        lines.append(f"plant '{model.name}' (nonlinear): eigenvalues [1/s] of its "
                     f'linearisation about the initial state ({_vector(model.state_names, x)}) '
                     f'and the inputs at start ({_vector(model.input_names, u)})')
    shown = one_of_each_pair(advice.eigenvalues)
    lines.append('  ' + (', '.join(format_eigenvalue(e) for e in shown) or 'none nonzero'))
    if advice.zero:
        lines.append(f'  at zero (pure integrators, no root error; skipped): {len(advice.zero)}')
    bandwidth = advice.bandwidth
    lines.append(f'step {advice.step_size:g} s, target |e_lambda| <= {advice.target:g}, input '
                 f"policy '{advice.policy}'"
                 + (f', input bandwidth {bandwidth:g} Hz' if bandwidth else ''))
    if bandwidth and 2.0 * bandwidth * advice.step_size > 1.0:
        lines.append(f'warning: the input bandwidth {bandwidth:g} Hz is above half the frame '
                     f'rate ({0.5 / advice.step_size:g} Hz): the step cannot carry the input')
    lines.append('')
    header = ['integrator', 'real time', 'max stable step [s]', '|e| at step',
              'target step [s]', 'evaluations/s', 'recommended step [s]']
    if bandwidth:
        header += ['input gain', 'input phase [rad]']
    rows, notes = [], []
    for m in advice.methods:
        if m.applicable:
            rows.append([m.integrator, 'yes' if m.realtime_compatible else 'no'])
            notes.append(f'{m.integrator}: not applicable: {m.applicable}')
            continue
        row = [m.integrator, 'yes' if m.realtime_compatible else 'no',
               number(m.max_stable_step), number(m.error_at_step, 3),
               number(m.target_step), number(m.evaluations_per_second),
               number(m.recommended_step)]
        if bandwidth:
            g = m.input_error
            row += ['-', '-'] if g is None else [f'{abs(g):.6f}',
                                                 f'{math.atan2(g.imag, g.real):.3g}']
        rows.append(row)
    lines += _table(header, [r + ['-'] * (len(header) - len(r)) for r in rows]) + notes
    oscillatory = [e for e in shown if e.imag != 0.0]
    for e in oscillatory:
        wn = abs(e)
        lines += ['', f'oscillatory mode {format_eigenvalue(e)} 1/s (natural frequency '
                  f'{wn:.4g} rad/s, damping ratio {-e.real / wn + 0.0:.4g}), errors at step '
                  f'{advice.step_size:g} s:']
        mode_rows = []
        for m in advice.methods:
            mode = next((d for d in m.modes if d.eigenvalue == e), None)
            if mode is not None:
                mode_rows.append([m.integrator, f'{mode.frequency_error:.3g}',
                                  f'{mode.damping_error:.3g}'])
        lines += _table(['integrator', 'natural frequency error (fraction)',
                         'damping ratio error'], mode_rows)
    lines += ['', recommendation(advice)]
    return lines


def recommendation(advice):
    """Return the recommendation line."""
    best = advice.best
    if best is None:
        return (f'recommendation: none: no integrator meets |e_lambda| <= {advice.target:g} in '
                f"real time with input policy '{advice.policy}'")
    step = best.run_step(advice.step_size)
    text = f'recommendation: {best.integrator} at step_size {step:g} s'
    if not math.isfinite(best.recommended_step):
        text += (" (any step meets the target for the plant's dynamics; sized at the step "
                 'judged: give --input-bandwidth to size it for the inputs)')
    mode = advice.best_mode
    if mode is not None:
        text += (f': |e_lambda| {mode.magnitude:.3g} <= {advice.target:g} (worst mode '
                 f'{format_eigenvalue(mode.eigenvalue)} 1/s)')
    if advice.best_input is not None:
        g = advice.best_input
        text += (f'; input at {advice.bandwidth:g} Hz: gain {abs(g):.6f}, phase '
                 f'{math.atan2(g.imag, g.real):.3g} rad (|G - 1| {abs(g - 1.0):.3g})')
    per_second = max(best.evaluations, 1) / step
    what = 'updates' if best.evaluations == 0 else 'derivative evaluations'
    text += f', {per_second:.4g} {what} per simulated second'
    share = advice.budget_share(best)
    timed = advice.update_time if best.evaluations == 0 else advice.derivative_time
    text += (f'; on this machine they take {100.0 * share:.3g} % of each {step:g} s frame '
             f'({timed * 1e6:.3g} us each)')
    return text


def csv_text(advice):
    """Return the CSV: the header, then one row per integrator (empty where not applicable)."""
    def cell(value):
        if value is None:
            return ''
        if isinstance(value, bool):
            return 'true' if value else 'false'
        if isinstance(value, str):
            return value
        return repr(float(value))

    lines = [','.join(CSV_COLUMNS)]
    for m in advice.methods:
        lines.append(','.join(cell(v) for v in (
            m.integrator, m.realtime_compatible, m.max_stable_step, m.error_at_step,
            m.target_step, m.evaluations_per_second)))
    return '\n'.join(lines) + '\n'


def main(argv=None):
    """Run ``advise``; return the exit status (0, or 2 for a bad argument)."""
    import numpy as np
    args = build_parser().parse_args(argv)
    try:
        setup, settings = prepare(args)
        model, u = setup.model, setup.operating_input
        x = np.asarray(model.initial_state(), dtype=float)
        with np.errstate(all='ignore'):
            eigenvalues = plant_eigenvalues(model, x, u)
        step = plant_settings.SPECS['step_size']
        result = advise(model, eigenvalues, settings['step_size'], settings['target_error'],
                        settings['input_policy'], settings['input_bandwidth'], x, u,
                        step_range=(step.minimum, step.maximum))
        text = '\n'.join(report_lines(model, result, x, u)) + '\n'
        if args.csv is not None:
            try:
                with open(args.csv, 'w', encoding='utf-8') as stream:
                    stream.write(csv_text(result))
            except OSError as err:
                raise ValueError(f"cannot write --csv '{args.csv}': "
                                 f'{err.strerror or err}') from None
        sys.stdout.write(text)
        sys.stdout.flush()
    except ValueError as err:
        print(f'{PROG}: error: {one_line(err)}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
