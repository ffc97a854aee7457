"""
SI units of the plants' signals: every one has a unit, and the units fit the equations.

The expected units are written here from the physics (a level is a length,
a flow a volume per second, a force in newtons, an angle in radians).  The
dimension check multiplies the signal units the models declare with the
units of their parameters (:class:`dynsim_ros.params.spec.Param`, declared
independently) through each model's equations, e.g. ``m x'' = f`` for the
table, and compares the two sides in the base units kg, m, s and rad.  The
report test runs two scenarios offline and reads the numbers back with
their units.
"""

from collections import Counter
from fractions import Fraction
import re

from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.output.report import format_report
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.models import MODELS
import pytest

EXPECTED = {
    'tank': {'level': 'm', 'inflow': 'm^3/s', 'outflow': 'm^3/s', 'spill': 'm^3/s'},
    'two_tank': {'level1': 'm', 'level2': 'm', 'inflow1': 'm^3/s', 'inflow2': 'm^3/s',
                 'flow12': 'm^3/s', 'outflow': 'm^3/s', 'volume': 'm^3'},
    'table': {'position': 'm', 'velocity': 'm/s', 'force': 'N', 'disturbance': 'N',
              'acceleration': 'm/s^2'},
    'aircraft_pitch': {'alpha': 'rad', 'pitch_rate': 'rad/s', 'pitch': 'rad',
                       'elevator': 'rad', 'elevator_cmd': 'rad', 'flight_path_angle': 'rad'},
}

#: Each unit symbol in the base units kg, m, s and rad.
_BASE = {'kg': {'kg': 1}, 'm': {'m': 1}, 's': {'s': 1}, 'rad': {'rad': 1}, '1': {},
         'N': {'kg': 1, 'm': 1, 's': -2}}

#: Plants with fixed names (``lti`` takes its names, and no units, from its parameters;
#: ``fmu`` from its file, checked in test_fmu.py).
PLANTS = sorted(name for name in MODELS if name not in ('lti', 'fmu'))


def _dimension(unit, power=1):
    """Return the base-unit exponents of a unit string such as ``N s/m`` or ``m^2.5/s``."""
    numerator, _, denominator = unit.partition('/')
    out = Counter()
    for sign, part in ((1, numerator), (-1, denominator)):
        for token in part.split():
            symbol, _, exponent = token.partition('^')
            for base, k in _BASE[symbol].items():
                out[base] += sign * power * k * Fraction(exponent or '1')
    return out


def _dims(*factors):
    """Return the dimension of a product; a factor is a unit or ``(unit, power)``."""
    out = Counter()
    for factor in factors:
        unit, power = (factor, 1) if isinstance(factor, str) else factor
        out.update(_dimension(unit, power))
    return {base: k for base, k in out.items() if k}


def _signals(model):
    """Return every state, input and output name of a model."""
    return tuple(dict.fromkeys(model.state_names + model.input_names + model.output_names))


@pytest.mark.parametrize('plant', PLANTS)
def test_every_signal_has_its_physical_unit(plant):
    """Each state, input and output has the unit written here, and no other name has one."""
    model = MODELS[plant]()
    names = _signals(model)
    assert {name: model.unit(name) for name in names} == EXPECTED[plant]
    assert set(model.units) <= set(names)
    for name in names:
        assert _dims(model.unit(name)), name  # known SI symbols (KeyError if not), not 1


def test_unknown_names_and_lti_are_unitless():
    """``unit`` gives '' for a name the model does not have and for every lti signal."""
    assert MODELS['tank']().unit('pressure') == ''
    lti = MODELS['lti'](state_names=['h'], input_names=['q'], output_names=['y'])
    assert [lti.unit(name) for name in ('h', 'q', 'y')] == ['', '', '']


def _tank_equations(model, unit, param):
    """Return both sides of each tank equation."""
    rate = _dims(param('area'), unit('level'), ('s', -1))
    return [
        (rate, _dims(unit('inflow'))),                                # A dH/dt = F1 - F0
        (_dims(unit('outflow')), _dims(unit('level'), (param('resistance'), -1))),  # H/R
        (_dims(unit('outflow')), _dims(param('discharge_coefficient'),
                                       (unit('level'), Fraction(1, 2)))),  # c sqrt(H)
        (_dims(unit('spill')), _dims(unit('inflow'))),                # spill = F1 - F0
        (_dims(param('max_level')), _dims(unit('level'))),
        (_dims(param('initial_level')), _dims(unit('level'))),
    ]


def _two_tank_equations(model, unit, param):
    """Return both sides of each two-tank equation."""
    return [
        (_dims(param('area1'), unit('level1'), ('s', -1)), _dims(unit('inflow1'))),
        (_dims(unit('inflow1')), _dims(unit('flow12'))),             # A1 H1' = F1 - F12
        (_dims(param('area2'), unit('level2'), ('s', -1)), _dims(unit('flow12'))),
        (_dims(unit('inflow2')), _dims(unit('outflow'))),            # A2 H2' = F12 + F2 - F0
        (_dims(unit('outflow')), _dims(unit('level2'), (param('resistance2'), -1))),
        (_dims(unit('flow12')), _dims(unit('level1'), (param('resistance12'), -1))),
        (_dims(unit('level1')), _dims(unit('level2'))),              # (H1 - H2)/R12
        (_dims(unit('volume')), _dims(param('area1'), unit('level1'))),  # A1 H1 + A2 H2
        (_dims(unit('volume')), _dims(param('area2'), unit('level2'))),
        (_dims(param('initial_level1')), _dims(unit('level1'))),
        (_dims(param('initial_level2')), _dims(unit('level2'))),
    ]


def _table_equations(model, unit, param):
    """Return both sides of each table equation."""
    force = _dims(unit('force'))
    return [
        (_dims(unit('velocity')), _dims(unit('position'), ('s', -1))),      # x' = v
        (_dims(unit('acceleration')), _dims(unit('velocity'), ('s', -1))),  # v' = a
        (_dims(param('mass'), unit('acceleration')), force),                # m x'' = f + d
        (_dims(param('damping'), unit('velocity')), force),                 # c x'
        (_dims(param('stiffness'), unit('position')), force),               # k x
        (_dims(unit('disturbance')), force),
        (_dims(param('initial_position')), _dims(unit('position'))),
        (_dims(param('initial_velocity')), _dims(unit('velocity'))),
    ]


def _aircraft_pitch_equations(model, unit, param):
    """Return both sides of each pitch-plant equation (the airframe's A mixes units)."""
    return [
        (_dims(unit('pitch'), ('s', -1)), _dims(unit('pitch_rate'))),       # theta' = q
        (_dims(param('actuator_time_constant'), unit('elevator'), ('s', -1)),
         _dims(unit('elevator_cmd'))),                                  # tau delta' = cmd - delta
        (_dims(unit('elevator')), _dims(unit('elevator_cmd'))),
        (_dims(param('elevator_limit')), _dims(unit('elevator_cmd'))),   # clip(cmd, +-limit)
        (_dims(unit('flight_path_angle')), _dims(unit('pitch'))),        # gamma = theta - alpha
        (_dims(unit('alpha')), _dims(unit('pitch'))),
        (_dims(param('initial_alpha')), _dims(unit('alpha'))),
        (_dims(param('initial_pitch_rate')), _dims(unit('pitch_rate'))),
        (_dims(param('initial_pitch')), _dims(unit('pitch'))),
    ]


EQUATIONS = {'tank': _tank_equations, 'two_tank': _two_tank_equations,
             'table': _table_equations, 'aircraft_pitch': _aircraft_pitch_equations}


@pytest.mark.parametrize('plant', PLANTS)
def test_units_fit_the_model_equations(plant):
    """Both sides of every equation of the model have the same dimension."""
    model = MODELS[plant]()
    params = {p.name: p.unit for p in model.parameters}
    assert sorted(EQUATIONS) == PLANTS
    for i, (lhs, rhs) in enumerate(EQUATIONS[plant](model, model.unit, params.__getitem__)):
        assert lhs == rhs, f'{plant} equation {i}: {lhs} != {rhs}'
        assert lhs, f'{plant} equation {i} is dimensionless'


def test_the_dimension_check_sees_a_wrong_unit():
    """A velocity in m (not m/s) breaks the table's ``x' = v``."""
    table = MODELS['table']()
    params = {p.name: p.unit for p in table.parameters}

    def wrong(name):
        """Return the table's units with the velocity's made a length."""
        return 'm' if name == 'velocity' else table.unit(name)
    lhs, rhs = _table_equations(table, wrong, params.__getitem__)[0]
    assert lhs != rhs


def _report(name):
    """Return the offline report of a scenario as one string, and its metrics."""
    scenario = load_scenario(name)
    trace = offline.run(scenario)
    passive = offline.passive_peak(scenario)[0] if scenario.disturbance_input else None
    evaluation = evaluate(scenario, trace, passive)
    return '\n'.join(format_report(scenario, trace, evaluation)), evaluation.metrics


_NUMBER = r'(-?[0-9.]+(?:e[-+]?[0-9]+)?)'


def test_setpoint_report_shows_the_units_of_its_signals():
    """The tank report gives the level in m and the valve command in m^3/s."""
    text, m = _report('tank')
    assert 'step: setpoint 0 -> 0.2 m;' in text
    final = re.search(rf'final level {_NUMBER} m vs setpoint 0\.2 m\)', text)
    assert float(final.group(1)) == pytest.approx(m['final_value'], rel=1e-3)
    peak = re.search(rf'peak level +{_NUMBER} m at {_NUMBER} s', text)
    assert float(peak.group(1)) == pytest.approx(m['peak'], rel=1e-3)
    command = re.search(rf'peak \|command\| +{_NUMBER} m\^3/s \(inflow\); whole run '
                        rf'\[{_NUMBER}, {_NUMBER}\] m\^3/s', text)
    assert float(command.group(1)) == pytest.approx(m['peak_command'], rel=1e-3)
    assert float(command.group(3)) == pytest.approx(m['command_max'], rel=1e-3)
    assert re.search(rf'command within \[0, 0\.001\] +measured \[{_NUMBER}, {_NUMBER}\] '
                     r'm\^3/s', text)


def test_disturbance_report_shows_the_units_of_its_signals():
    """The table report gives positions in m, the step and the force command in N."""
    text, m = _report('table')
    assert re.search(r'step: disturbance \(disturbance\) 0 -> 53\.3787 N;', text)
    peak = re.search(rf'peak \|position\| +{_NUMBER} m at {_NUMBER} s after the step', text)
    assert float(peak.group(1)) == pytest.approx(m['peak'], rel=1e-3)
    passive = re.search(rf'passive peak +{_NUMBER} m \(same plant', text)
    assert float(passive.group(1)) == pytest.approx(m['passive_peak'], rel=1e-3)
    assert re.search(rf'peak \|command\| +{_NUMBER} N \(force\); whole run '
                     rf'\[{_NUMBER}, {_NUMBER}\] N', text)
    assert re.search(r'reduction factor +[0-9.]+ x', text)
