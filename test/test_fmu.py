"""The ``fmu`` plant model, ROS-free: test FMUs built from C against the built-in tank."""

from dynsim_ros.models.fmu import FMUModel, ros_name
from dynsim_ros.models.tank import Tank
from dynsim_ros.numerics.integrators import IntegratorError, make_integrator
from dynsim_ros.numerics.integrators.stability import check_step
from dynsim_ros.numerics.open_loop import run
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.signals import Signal
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.settings.plant_setup import open_loop_setup
import numpy as np
import pytest

#: Inflow [m^3/s] of the runs: a step at 0.5 s, from one in the book's range.
INFLOW = 'step:0.0005,0.002,0.5'
TOL = 1e-12


def _inputs():
    return {'inflow': Signal(INFLOW)}


def _run(plant, values, integrator, policy, step, duration, inputs):
    """Return ``open_loop.run`` of the plant set up with these node settings."""
    setup = open_loop_setup(plant, {**values, 'integrator': integrator, 'input_policy': policy,
                                    'step_size': step}, inputs)
    return run(setup, duration)


@pytest.mark.parametrize('variant', ['tank_me', 'tank3_me'])  # FMI 2.0, 3.0
@pytest.mark.parametrize('integrator, policy', [
    ('rk4', 'exact'), ('rk4', 'hold'), ('euler', 'hold'), ('rk2_heun', 'exact'),
    ('rk3_rt', 'subframe'), ('ab3', 'hold'), ('rtam2', 'subframe'),
    ('ab2', 'extrapolate_linear'), ('rk2_midpoint', 'delay')])
def test_model_exchange_tank_equals_builtin_tank_frame_for_frame(fmus, variant, integrator,
                                                                 policy):
    values = {'area': 1.5, 'resistance': 900.0, 'initial_level': 0.7}
    fmu = {'fmu_path': fmus[variant], **values}
    t_f, x_f, y_f = _run('fmu', fmu, integrator, policy, 0.02, 6.0, _inputs())
    t_b, x_b, y_b = _run('tank', values, integrator, policy, 0.02, 6.0, _inputs())
    assert len(t_f) == 301
    assert np.array_equal(t_f, t_b)
    assert np.max(np.abs(x_f - x_b)) <= TOL
    assert np.max(np.abs(y_f - y_b)) <= TOL
    assert x_f[-1, 0] != pytest.approx(0.7)  # the level moved


@pytest.mark.parametrize('variant', ['tank_me', 'tank3_me'])
def test_model_exchange_signals_parameters_and_units_come_from_the_description(fmus, variant):
    fmu = FMUModel(fmu_path=fmus[variant])
    assert fmu.state_names == ('level',)
    assert fmu.input_names == ('inflow',)
    assert fmu.output_names == ('level', 'outflow', 'spill')
    assert fmu.units == {'level': 'm', 'inflow': 'm3/s', 'outflow': 'm3/s', 'spill': 'm3/s'}
    assert fmu.input_range('inflow') == (0.0, np.inf)
    specs = {p.name: p for p in FMUModel.parameter_specs({'fmu_path': fmus[variant]})}
    assert list(specs) == ['fmu_path', 'area', 'resistance', 'initial_level']
    assert specs['fmu_path'].read_only
    assert (specs['area'].default, specs['area'].unit, specs['area'].read_only) == (
        0.9290304, 'm2', False)  # tunable
    assert specs['resistance'].minimum == 1e-9
    assert specs['initial_level'].read_only  # fixed
    assert fmu.params == {'fmu_path': fmus[variant], 'area': 0.9290304,
                          'resistance': 1291.669, 'initial_level': 1.2192}
    assert np.array_equal(fmu.initial_state(), [1.2192])
    assert fmu.stop_time is None
    assert FMUModel.parameter_specs() == FMUModel.parameters


@pytest.mark.parametrize('variant', ['tank_me', 'tank_me_fd', 'tank3_me'])
def test_jacobian_from_directional_derivatives_or_differences(fmus, variant):
    fmu = FMUModel(fmu_path=fmus[variant], area=2.0, resistance=500.0)
    assert fmu.description.directional == (variant != 'tank_me_fd')
    a, b = fmu.linearize(np.array([0.4]), np.array([0.001]))
    assert a.shape == b.shape == (1, 1)
    assert a[0, 0] == pytest.approx(-1.0 / 1000.0, rel=1e-8)
    assert b[0, 0] == pytest.approx(0.5, rel=1e-8)
    report = check_step(fmu, 'euler', 1.0)
    assert report.max_step == pytest.approx(2000.0, rel=1e-6)  # 2 tau for Euler


def test_names_map_to_ros_names_by_the_documented_rule(fmus):
    assert ros_name('tank.level') == 'tank_level'
    assert ros_name('pipe[2].flow') == 'pipe_2_flow'
    assert ros_name('__x__') == 'x'
    assert ros_name('2nd') == 'v2nd'
    assert ros_name('a..b') == 'a_b'
    fmu = FMUModel(fmu_path=fmus['dotted'])
    assert fmu.state_names == ('tank_level',)
    assert fmu.input_names == ('tank_in_flow_1',)
    assert fmu.output_names == ('tank_level', 'outflow', 'spill')
    assert fmu.unit('tank_level') == 'm'


def test_a_step_event_at_run_time_is_an_error_not_integrated_across(fmus):
    fmu = {'fmu_path': fmus['step_event']}  # asks for event mode above 1.25 m
    with pytest.raises(ValueError, match='enter event mode'):
        _run('fmu', fmu, 'rk4', 'hold', 1.0, 200.0, {'inflow': Signal('const:0.01')})
    t, x, _ = _run('fmu', fmu, 'rk4', 'hold', 1.0, 20.0, {'inflow': Signal('const:0.0')})
    assert len(t) == 21 and x[-1, 0] < 1.2192  # draining: no event


def _refused(path, **values):
    with pytest.raises(ParameterError) as info:
        FMUModel(fmu_path=path, **values)
    assert info.value.name == 'fmu_path'
    return str(info.value)


@pytest.mark.parametrize('variant, words', [
    ('missing', 'there is no such file'),
    ('not_a_zip', 'this file is not one'),
    ('no_binary', 'a binary for this platform'),
    ('wrong_guid', 'fmi2Instantiate failed; the FMU says: GUID does not match this binary'),
    ('integer_input', "input 'inflow' is Integer"),
    ('collision', "'outflow_' and 'outflow' both map to 'outflow'"),
    ('event_indicator', 'this one has 1, and events are not supported'),
    ('time_event', 'this one has one at t = 1 s'),
])
def test_bad_fmus_get_one_clear_message(fmus, variant, words):
    message = _refused(fmus[variant])
    assert message.startswith(f"parameter 'fmu_path' = '{fmus[variant]}' is not allowed: ")
    assert words in message
    assert '\n' not in message


def test_a_parameter_named_like_a_node_setting_is_refused(fmus):
    from dynsim_ros.settings.plant import all_parameters
    assert [p.name for p in FMUModel.parameter_specs({'fmu_path': fmus['setting_name']})][
        1] == 'step_size'
    with pytest.raises(ValueError, match="parameter 'step_size' has the name of a node setting"):
        all_parameters('fmu', {'fmu_path': fmus['setting_name']})


def test_an_empty_path_is_refused():
    assert 'the path of an FMU file' in _refused('')


@pytest.mark.parametrize('variant', ['tank_me', 'tank3_cs'])
def test_a_failing_initialisation_is_refused_naming_the_parameters(fmus, variant):
    message = _refused(fmus[variant], area=0.0)
    assert 'initialises with its parameters' in message and 'area = 0.0' in message
    assert message.endswith('; the FMU says: area and resistance must be > 0')
    with pytest.raises(ParameterError, match="'resistance' = 0.0"):
        FMUModel(fmu_path=fmus[variant], resistance=0.0)  # below the FMU's min
    with pytest.raises(ParameterError, match='unknown parameter'):
        FMUModel(fmu_path=fmus[variant], diameter=1.0)


@pytest.mark.parametrize('variant', ['tank_cs', 'tank3_cs'])
def test_cosimulation_fmu_steps_itself_once_per_frame(fmus, variant):
    fmu = FMUModel(fmu_path=fmus[variant], area=1.5)
    assert fmu.cosimulation and fmu.state_names == ()
    assert fmu.output_names == ('level', 'outflow', 'spill')
    assert [p.name for p in fmu.parameters if p.read_only] == ['fmu_path', 'initial_level']
    # Its doStep is the exact solution for a held inflow: as zoh on the tank.
    setup = open_loop_setup('fmu', {'fmu_path': fmus[variant], 'area': 1.5,
                                    'integrator': 'fmu_cosimulation', 'input_policy': 'hold',
                                    'step_size': 0.05}, _inputs())
    t_c, _, y_c = run(setup, 8.0)
    _, _, y_z = _run('tank', {'area': 1.5}, 'zoh', 'hold', 0.05, 8.0, _inputs())
    assert len(t_c) == 161
    assert np.max(np.abs(y_c - y_z)) <= TOL
    # A second run starts again from the initial level (the FMU is reset).
    assert np.array_equal(run(setup, 8.0)[2], y_c)
    assert check_step(fmu, 'fmu_cosimulation', 0.05).stable


def test_cosimulation_integrator_and_model_exchange_fmu_refuse_each_other(fmus):
    cs = FMUModel(fmu_path=fmus['tank_cs'])
    me = FMUModel(fmu_path=fmus['tank_me'])
    with pytest.raises(IntegratorError, match="use integrator 'fmu_cosimulation', not 'rk4'"):
        make_integrator('rk4').check(cs)
    with pytest.raises(IntegratorError, match='fmu_cosimulation'):
        make_integrator('zoh').check(cs)
    for model in (me, Tank()):
        with pytest.raises(IntegratorError, match='steps Co-Simulation FMUs only'):
            make_integrator('fmu_cosimulation').check(model)


@pytest.mark.parametrize('variant, integrator', [
    ('tank_me', 'rk4'), ('tank_cs', 'fmu_cosimulation')])
def test_the_stop_time_ends_a_run_at_its_last_frame(fmus, variant, integrator):
    stopping = FMUModel(fmu_path=fmus[variant + '_stop'])
    assert stopping.stop_time == 0.5
    assert FMUModel(fmu_path=fmus[variant]).stop_time is None
    t, x, y = _run('fmu', {'fmu_path': fmus[variant + '_stop']}, integrator, 'hold', 0.03,
                   2.0, _inputs())
    assert t[-1] == pytest.approx(0.48) and len(t) == 17  # 16 * 0.03 <= 0.5 < 17 * 0.03
    t_free, x_free, y_free = _run('fmu', {'fmu_path': fmus[variant]}, integrator, 'hold', 0.03,
                                  2.0, _inputs())
    assert len(t_free) == 67
    assert np.array_equal(y, y_free[:17]) and np.array_equal(x, x_free[:17])
    sim = Simulation(stopping, make_integrator(integrator), make_policy('hold'), 0.25)
    assert sim.end_frame == 2
    sim.advance(lambda c: [0.001])
    assert not sim.finished
    sim.advance(lambda c: [0.001])
    assert sim.finished and sim.t == 0.5
    with pytest.raises(ValueError, match='stops at its stop time, t = 0.5 s'):
        sim.advance(lambda c: [0.001])
    sim.reset()
    assert not sim.finished


def _scenario_file(tmp_path, plant, extra):
    """Write the shipped tank scenario with ``plant`` and extra plant parameters; return it."""
    import yaml
    from dynsim_ros.loop.scenario import config_path
    data = yaml.safe_load(config_path('tank').read_text())
    block = data['/tank/tank']['ros__parameters']
    for name in ('outflow_model', 'max_level'):  # the FMU tank has neither
        block.pop(name)
    block.update(extra)
    data['dynsim_loop']['ros__parameters']['plant'] = plant
    data[f'/tank/{plant}'] = data.pop('/tank/tank')
    path = tmp_path / f'{plant}.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_a_loop_scenario_with_plant_fmu_runs_as_with_the_builtin_tank(fmus, tmp_path):
    from dynsim_ros.loop import offline
    from dynsim_ros.loop.scenario import load_scenario, ScenarioError
    fmu = load_scenario('tank', path=_scenario_file(tmp_path, 'fmu',
                                                    {'fmu_path': fmus['tank_me']}))
    tank = load_scenario('tank', path=_scenario_file(tmp_path, 'tank', {}))
    assert fmu.plant == 'fmu' and fmu.unit('level') == 'm'
    a, b = offline.run(fmu), offline.run(tank)
    assert len(a.output.t) == len(b.output.t) > 1000
    assert np.max(np.abs(a.output.v - b.output.v)) <= TOL
    assert np.max(np.abs(a.command.v - b.command.v)) <= TOL
    assert a.output.v.max() > 0.19  # the level reached the setpoint
    with pytest.raises(ScenarioError, match="plant fmu: parameter 'fmu_path'"):
        load_scenario('tank', path=_scenario_file(tmp_path, 'fmu',
                                                  {'fmu_path': fmus['no_binary']}))
