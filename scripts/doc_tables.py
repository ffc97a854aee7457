#!/usr/bin/env python3
"""
Write the documentation's tables of facts from the code and from an offline run.

Each table lives in one Markdown file between the lines
``<!-- BEGIN generated: NAME -->`` and ``<!-- END generated: NAME -->``; this
script rewrites what is between them and leaves the rest of the file alone.

Usage::

    python3 scripts/doc_tables.py           # rewrite every table
    python3 scripts/doc_tables.py --check   # exit 1 naming each table that differs

The tables (``TABLES``): the plants, their parameters and input ranges
(``MODELS``), the integrators (``INTEGRATORS``) and input policies
(``POLICIES``), the executables (``setup.py``'s console scripts) and every
shipped scenario's offline result (``loop NAME --offline``, deterministic).
``test/test_doc_tables.py`` runs ``--check``.
"""

import argparse
import ast
from fractions import Fraction
import functools
import inspect
import math
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dynsim_ros.loop import offline  # noqa: E402, I100
from dynsim_ros.loop.judging.evaluation import evaluate  # noqa: E402
from dynsim_ros.loop.output.report import fault_lines, verdict_lines  # noqa: E402
from dynsim_ros.loop.scenario import (  # noqa: E402
    FAULT_SCENARIO_NAMES, load, SCENARIO_NAMES)
from dynsim_ros.models import MODELS  # noqa: E402
from dynsim_ros.nodes.entry import MAINS  # noqa: E402
from dynsim_ros.numerics.integrators import INTEGRATORS  # noqa: E402
from dynsim_ros.numerics.policies import POLICIES  # noqa: E402
from dynsim_ros.params.spec import NO_LIMIT, ParameterError  # noqa: E402
from dynsim_ros.settings.plant import executable  # noqa: E402
import yaml  # noqa: E402

BEGIN = '<!-- BEGIN generated: {} -->'
END = '<!-- END generated: {} -->'
NOTE = '<!-- written by scripts/doc_tables.py: edit the code, then run it -->'


def _first_line(doc):
    """Return the first sentence-line of a docstring, Markdown code for ReST code."""
    line = (doc or '').strip().splitlines()[0] if doc and doc.strip() else ''
    return line.replace('``', '`').replace(':class:', '').rstrip('.')


def _row(cells):
    """Return one Markdown table row."""
    return '| ' + ' | '.join(str(c).replace('|', '\\|') for c in cells) + ' |'


def _table(header, rows):
    """Return a Markdown table as lines."""
    return [_row(header), _row(['---'] * len(header))] + [_row(r) for r in rows]


def _number(value):
    """Return a parameter value as short text."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        if math.isinf(value) or abs(value) >= NO_LIMIT:
            return 'none'
        return f'{value:.7g}'
    if isinstance(value, (tuple, list)):
        return '[' + ', '.join(_number(v) for v in value) + ']'
    if isinstance(value, str):
        return f'`{value}`' if value else "`''`"
    return str(value)


def _signals(model, names):
    """Return signal names with their units, e.g. ```level` [m]``."""
    out = []
    for name in names:
        unit = model.unit(name)
        out.append(f'`{name}` [{unit}]' if unit else f'`{name}`')
    return ', '.join(out)


def _default_models():
    """Return ``{plant: model built from its defaults, or the ParameterError}``."""
    built = {}
    for plant, cls in MODELS.items():
        try:
            built[plant] = cls()
        except ParameterError as err:
            built[plant] = err
    return built


def _presets():
    """Return ``{plant: [preset names]}``: config files with a block keyed by the plant."""
    presets = {}
    for path in sorted((ROOT / 'config').glob('*.yaml')):
        if path.name.startswith('scenario_'):
            continue
        keys = yaml.safe_load(path.read_text()) or {}
        for plant in MODELS:
            if plant in keys:
                presets.setdefault(plant, []).append(path.stem)
    return presets


def plants():
    """Return the plant table: executable, states, inputs, outputs, presets."""
    presets = _presets()
    rows = []
    for plant, model in _default_models().items():
        exe = f'`{executable(plant)}` (`{plant}`)'
        kept = ', '.join(f'`{p}`' for p in presets.get(plant, [])) or '-'
        if isinstance(model, ParameterError):
            given = f'those of the file `{model.name}` names'
            rows.append([exe, given, given, given, kept])
            continue
        rows.append([exe, _signals(model, model.state_names),
                     _signals(model, model.input_names), _signals(model, model.output_names),
                     kept])
    return _table(['executable (node name)', 'states', 'inputs', 'outputs',
                   'presets in `config/`'], rows)


def model_parameters():
    """Return one parameter table per plant: name, default, unit, meaning."""
    lines = []
    for plant, model in _default_models().items():
        lines += ['', f'`{plant}`:', '']
        if isinstance(model, ParameterError):
            lines.append(f"its parameters are the FMU's (`{model.name}`: see [fmu.md](fmu.md))")
            continue
        lines += _table(['parameter', 'default', 'unit', 'meaning'], [
            [f'`{p.name}`', _number(p.default), p.unit, p.description]
            for p in model.parameters])
    return lines[1:]


def input_ranges():
    """Return the input-range table: plant, input, range of the defaults, parameter."""
    rows = []
    for plant, model in _default_models().items():
        if isinstance(model, ParameterError):
            rows.append([f'`{plant}`', 'each Real input',
                         "its `min`, `max` in the FMU's model description (none: unbounded)",
                         '-'])
            continue
        names = {p.name: p for p in model.parameters}
        for name in model.input_names:
            low, high = model.input_range(name)
            spec = names.get(f'max_{name}') or names.get('max_inputs')
            unit = model.unit(name)
            rows.append([f'`{plant}`', f'`{name}`',
                         f'[{_number(float(low))}, {_number(float(high))}] {unit}'.rstrip(),
                         f'`{spec.name}` ({spec.description})' if spec else '-'])
    return _table(['plant', 'input', 'allowed range (defaults)', 'set by'], rows)


def _fraction(c):
    """Return a stage time as a fraction, e.g. ``1/3``."""
    f = Fraction(c).limit_denominator(12)
    return str(f)


def _steady(cls):
    """Return an integrator past its starter (a multistep method's steady state)."""
    integrator = cls()
    model = MODELS['lti']()
    x, t = model.initial_state(), 0.0
    while getattr(integrator, 'starting', False):
        x = integrator.step(model, t, x, 0.01, lambda c: [0.0])
        t += 0.01
    return integrator


def integrators():
    """Return the integrator table from the registry and each class."""
    rows = []
    for name, cls in INTEGRATORS.items():
        integrator = _steady(cls)
        if math.isinf(cls.order):
            order = 'exact for held inputs'
        elif cls.steps_model:
            order = "the model's own solver"
        else:
            order = str(cls.order)
        starter = getattr(cls, 'starter', None)
        stages = ', '.join(_fraction(c) for c in integrator.stage_times)
        if starter is not None:
            stages += f' (first frames: `{starter.name}`)'
        rows.append([f'`{name}`', _first_line(cls.__doc__).split('; ')[0], order, stages,
                     integrator.evaluations, 'yes' if integrator.realtime_compatible else 'no'])
    return _table(['name', 'method', 'order', 'stage times', 'evaluations per frame',
                   'real-time compatible'], rows)


def policies():
    """Return the input-policy table from the registry."""
    return _table(['policy', 'what a stage gets'], [
        [f'`{name}`', _first_line(cls.__doc__)] for name, cls in POLICIES.items()])


def _console_scripts():
    """Return ``setup.py``'s console scripts, ``['name = module:function', ...]``."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], 'id', '') == \
                'console_scripts':
            code = compile(ast.Expression(node.value), 'setup.py', 'eval')
            return eval(code, {'MODELS': MODELS, 'executable': executable,  # noqa: S307
                               'MAINS': MAINS})
    raise RuntimeError('setup.py has no console_scripts list')


def executables():
    """Return the executable table: name and what it is (its module's docstring)."""
    plant_of = {executable(plant): plant for plant in MODELS}
    rows = []
    for entry in _console_scripts():
        name, target = (s.strip() for s in entry.split('='))
        module = MAINS.get(name, target.split(':')[0])
        if name in plant_of:
            cls = MODELS[plant_of[name]]
            what = _first_line(inspect.getmodule(cls).__doc__)
            word = what.split()[0]
            if word[1:].islower() or len(word) == 1:
                what = what[0].lower() + what[1:]
            what = f'plant node `{cls.name}`, {what}'
        else:
            path = ROOT / (module.replace('.', '/') + '.py')
            what = _first_line(ast.get_docstring(ast.parse(path.read_text())))
            what = re.sub(r'^`\w+`: ', '', re.sub(r'^The `\w+` node: ', 'node: ', what))
        rows.append([f'`{name}`', what])
    return _table(['executable', 'what it is'], rows)


def _cell(lines):
    """Return report lines as one table cell."""
    return '; '.join(' '.join(line.split()) for line in lines)


def scenarios():
    """Return every shipped scenario's offline result, as ``loop NAME --offline`` prints it."""
    rows = []
    for name in SCENARIO_NAMES + FAULT_SCENARIO_NAMES:
        scenario = load(name)
        offline.check(scenario)
        passive = offline.passive_peak(scenario)[0] if scenario.disturbance_input else None
        evaluation = evaluate(scenario, offline.run(scenario), passive)
        command_unit = scenario.unit(scenario.command_input)
        rows.append([f'`loop {name} --offline`', scenario.description,
                     _cell(verdict_lines(evaluation, command_unit)),
                     _cell(fault_lines(scenario, evaluation)) or '-'])
    return _table(['command', 'the loop', 'requirements, measured', 'scheduled faults'], rows)


#: Each table: its file (from the repository root) and the function that writes it.
TABLES = {
    'plants': ('doc/plant.md', plants),
    'model_parameters': ('doc/plant.md', model_parameters),
    'input_ranges': ('doc/plant.md', input_ranges),
    'integrators': ('doc/integrators.md', integrators),
    'policies': ('doc/integrators.md', policies),
    'executables': ('README.md', executables),
    'scenarios': ('README.md', scenarios),
}


@functools.lru_cache(maxsize=None)
def block(name):
    """Return the text that belongs between the markers of table ``name``."""
    return '\n'.join([NOTE] + TABLES[name][1]()) + '\n'


def _span(text, name, path):
    """Return ``(start, end)`` of the text between the markers of ``name`` in ``text``."""
    begin, end = BEGIN.format(name), END.format(name)
    if text.count(begin) != 1 or text.count(end) != 1:
        raise ValueError(f'{path}: needs exactly one "{begin}" and one "{end}" line')
    start = text.index(begin) + len(begin) + 1
    stop = text.index(end)
    if stop < start:
        raise ValueError(f'{path}: "{end}" comes before "{begin}"')
    return start, stop


def stale(root=ROOT):
    """
    Return ``[(file, table), ...]`` whose committed text differs from :func:`block`.

    Raises
    ------
    ValueError
        When a file lacks a table's markers or has them twice.

    """
    out = []
    for name, (path, _) in TABLES.items():
        text = (root / path).read_text()
        start, stop = _span(text, name, path)
        if text[start:stop] != block(name):
            out.append((path, name))
    return out


def write(root=ROOT):
    """Rewrite every table; return the ``(file, table)`` pairs that changed."""
    changed = []
    for name, (path, _) in TABLES.items():
        text = (root / path).read_text()
        start, stop = _span(text, name, path)
        new = block(name)
        if text[start:stop] != new:
            (root / path).write_text(text[:start] + new + text[stop:])
            changed.append((path, name))
    return changed


def main(argv=None):
    """Rewrite the tables, or with ``--check`` report the stale ones (exit 1)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    p.add_argument('--check', action='store_true',
                   help='change nothing; exit 1 if a committed table differs')
    args = p.parse_args(argv)
    try:
        pairs = stale() if args.check else write()
    except ValueError as err:
        print(f'doc_tables: error: {err}', file=sys.stderr)
        return 2
    what = ('differs from what the code gives now: run python3 scripts/doc_tables.py'
            if args.check else 'rewritten')
    for path, name in pairs:
        print(f'{path}: table {name} {what}')
    return 1 if args.check and pairs else 0


if __name__ == '__main__':
    sys.exit(main())
