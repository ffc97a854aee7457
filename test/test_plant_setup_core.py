"""
The one plant setup, ROS-free: what it checks, in which words, and what it builds.

``setup_plant`` checks the model, the reserved topic names, the failsafe
inputs, the integrator and policy, then the stability of the inner step
``step_size / substeps`` about the inputs in force at ``t = 0``.
"""

import math
import warnings

from dynsim_ros.models import make_model, MODELS
from dynsim_ros.models.lti import LTI
from dynsim_ros.numerics.integrators import IntegratorError, make_integrator
from dynsim_ros.numerics.integrators.stability import StabilityError
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.settings.plant_setup import (
    check_names, failsafe_vector, inner_step_message, open_loop_setup, setup_plant)
import numpy as np
import pytest

#: The node's own topics, as every reserved-name message lists them.
TOPICS = 'state, diagnostics, clock, rosout, parameter_events'


def _sqrt_tank_euler_limit(area, inflow):
    """Return Euler's largest stable step for a sqrt-law tank settling at ``inflow``."""
    c = 8.5484e-4                                       # the tank's default coefficient
    level = (inflow / c) ** 2
    return 2.0 / (c / (2.0 * math.sqrt(level)) / area)


def test_operating_point_is_the_inputs_at_start():
    """A sqrt tank starting empty is judged about its failsafe inflow, or its input at t = 0."""
    values = {'outflow_model': 'sqrt', 'initial_level': 0.0, 'area': 0.1,
              'integrator': 'euler', 'step_size': 10.0}
    # Zero inflow: an empty sqrt tank is neutral, no step limit.
    assert math.isinf(setup_plant('tank', values).report.max_step)
    limit = _sqrt_tank_euler_limit(0.1, 1e-3)
    node = setup_plant('tank', {**values, 'failsafe_inputs': (1e-3,)})
    assert node.report.max_step == pytest.approx(limit, rel=1e-3)
    assert list(node.failsafe) == [1e-3] and list(node.operating_input) == [1e-3]
    offline = setup_plant('tank', {**values, 'input_policy': 'exact'},
                          inputs=lambda model: (lambda t: [1e-3]))
    assert offline.report.max_step == node.report.max_step
    # The root error is about the same point: an empty tank at zero inflow has the
    # eigenvalue 0 (no error); at 1e-3 m^3/s lambda = -c / (2 sqrt(level)) / area.
    assert setup_plant('tank', values).root_error is None
    lam = -2.0 / limit                                  # Euler's limit is 2 / |lambda|
    z = lam * 10.0
    assert node.root_error == pytest.approx(abs(math.log(1.0 + z) / z - 1.0), rel=1e-2)
    assert offline.root_error == node.root_error


def test_refusals_of_the_recipe():
    """Reserved names, failsafe length and an unknown plant are refused with their reason."""
    with pytest.raises(ValueError, match="'input_names'.*not topics of the node"):
        setup_plant('lti', {'a': (-1.0,), 'b': (1.0,), 'c': (1.0,), 'd': (0.0,),
                            'input_names': ('state',)})
    with pytest.raises(ValueError, match='one value per input'):
        setup_plant('tank', {'failsafe_inputs': (1.0, 2.0)})
    with pytest.raises(ValueError, match='valid plants: tank'):
        setup_plant('boiler', {})
    with pytest.raises(ValueError, match="'exact' needs the input"):
        setup_plant('tank', {'input_policy': 'exact'})


def test_unstable_step_allowed_gives_one_warning():
    """An allowed unstable step sets up, and its warning is the stability message."""
    setup = setup_plant('tank', {'integrator': 'euler', 'step_size': 3000.0,
                                 'allow_unstable': True})
    assert not setup.report.stable
    assert setup.warning.startswith(setup.report.message)
    assert 'largest stable step is 2400 s' in setup.warning
    assert setup_plant('tank', {}).warning == ''


def test_model_and_method_change_together():
    """Simulation.replace checks the combination after the change, not each half."""
    pitch = make_model('aircraft_pitch')
    sim = Simulation(pitch, make_integrator('rk4'), make_policy('hold'), 0.01)
    linear = make_model('aircraft_pitch', {'elevator_limit': 0.0})
    with pytest.raises(IntegratorError):
        sim.replace_integrator(make_integrator('zoh'))     # zoh cannot take the old model
    sim.replace(model=linear, integrator=make_integrator('zoh'))
    assert sim.model is linear and sim.integrator.name == 'zoh'


# --- failsafe inputs ---------------------------------------------------------------------


def test_failsafe_empty_is_zeros_one_per_input():
    """No failsafe values (empty or None): a float zero for each input."""
    two_tank = make_model('two_tank')                # inputs inflow1, inflow2
    for given in ((), None):
        vector = failsafe_vector(two_tank, given)
        assert vector.dtype == np.float64 and vector.tolist() == [0.0, 0.0]


def test_failsafe_values_within_range_are_kept_bounds_included():
    """Each value within its input's range [0, 10], the bounds themselves allowed."""
    vector = failsafe_vector(make_model('two_tank'), (0.0, 10.0))
    assert vector.dtype == np.float64 and vector.tolist() == [0.0, 10.0]
    assert failsafe_vector(make_model('two_tank'), (0, 10)).dtype == np.float64


def test_failsafe_wrong_length_names_the_inputs():
    """One value for two inputs: the message lists the inputs and allows empty."""
    with pytest.raises(ParameterError) as err:
        failsafe_vector(make_model('two_tank'), (1.0,))
    assert (err.value.name, err.value.value) == ('failsafe_inputs', [1.0])
    assert err.value.allowed == 'one value per input (inflow1, inflow2), or empty'


@pytest.mark.parametrize('given, where', [
    ((1.0, 11.0), 'inflow2: [0, 10]'),
    ((-0.1, 0.0), 'inflow1: [0, 10]'),
])
def test_failsafe_out_of_range_names_the_input_and_its_range(given, where):
    """A value outside its input's range: that input and its range are named."""
    with pytest.raises(ParameterError) as err:
        failsafe_vector(make_model('two_tank'), given)
    assert (err.value.name, err.value.value) == ('failsafe_inputs', list(given))
    assert err.value.allowed == f"values within each input's range ({where})"


# --- reserved names ----------------------------------------------------------------------


@pytest.mark.parametrize('key, name', [
    ('state_names', 'state'), ('state_names', 'diagnostics'), ('input_names', 'clock'),
    ('output_names', 'rosout'), ('output_names', 'parameter_events'),
])
def test_a_name_that_is_a_node_topic_is_refused(key, name):
    """State, input and output names may not be the node's own topics."""
    with pytest.raises(ParameterError) as err:
        check_names(make_model('lti', {key: [name]}))
    assert (err.value.name, err.value.value) == (key, [name])
    assert err.value.allowed == f'names that are not topics of the node itself ({TOPICS})'


def test_state_names_are_checked_first():
    """Two bad kinds of names: the state names are reported."""
    with pytest.raises(ParameterError) as err:
        check_names(make_model('lti', {'state_names': ['clock'], 'input_names': ['state']}))
    assert err.value.name == 'state_names'


def test_other_names_pass():
    """Names that are no node topic (``states``, ``my_clock``) are fine."""
    check_names(make_model('lti', {'state_names': ['states'], 'input_names': ['my_clock'],
                                   'output_names': ['rosout2']}))


# --- the inner step ----------------------------------------------------------------------

UNSTABLE = ("step_size 0.025 s is unstable for 'euler' on 'lti' (limiting eigenvalue -100 "
            '1/s); the largest stable step is 0.02 s; choose a smaller step_size, another '
            'integrator, or allow_unstable')


def test_inner_step_message_of_one_substep_is_unchanged():
    """Without sub-steps the checked step is step_size itself."""
    assert inner_step_message(UNSTABLE, 0.025, 1) == UNSTABLE


def test_inner_step_message_speaks_of_the_inner_step_and_more_substeps():
    """``step_size X`` becomes the inner step's formula; more substeps is one more way out."""
    assert inner_step_message(UNSTABLE, 0.05, 2) == (
        "the inner step step_size / substeps = 0.05 s / 2 = 0.025 s is unstable for 'euler' "
        "on 'lti' (limiting eigenvalue -100 1/s); the largest stable step is 0.02 s; choose "
        'more substeps, a smaller step_size, another integrator, or allow_unstable')


def test_inner_step_message_without_the_prefix_only_adds_substeps():
    """A message not starting with ``step_size `` keeps its head."""
    text = 'no good: choose a smaller step_size, or not'
    assert inner_step_message(text, 0.1, 3) == (
        'no good: choose more substeps, a smaller step_size, or not')


# lti x' = -100 x + u: Euler is stable for h <= 2 / 100 = 0.02 s.
STIFF = {'a': (-100.0,), 'integrator': 'euler', 'step_size': 0.05, 'substeps': 2}


def test_unstable_inner_step_is_refused_in_its_words():
    """0.05 s / 2 = 0.025 s > 0.02 s: a StabilityError about the inner step."""
    with pytest.raises(StabilityError) as err:
        setup_plant('lti', STIFF)
    text = str(err.value)
    assert text.startswith('the inner step step_size / substeps = 0.05 s / 2 = 0.025 s is '
                           "unstable for 'euler' on 'lti'")
    assert 'largest stable step is 0.02 s; choose more substeps, a smaller step_size,' in text


def test_allowed_unstable_inner_step_warns_of_it():
    """allow_unstable: it sets up, and the warning is that message, running anyway."""
    setup = setup_plant('lti', {**STIFF, 'allow_unstable': True})
    assert not setup.report.stable
    assert setup.warning.startswith('the inner step step_size / substeps = 0.05 s / 2 = '
                                    '0.025 s is unstable')
    assert setup.warning.endswith('or allow_unstable (running anyway: allow_unstable is true)')


def test_stable_with_enough_substeps():
    """0.05 s / 5 = 0.01 s <= 0.02 s: stable, no warning; the simulation steps 0.01 s."""
    setup = setup_plant('lti', {**STIFF, 'substeps': 5})
    assert setup.report.stable and setup.warning == ''
    assert setup.substeps == 5 and type(setup.substeps) is int
    assert setup.step_size == 0.05 and type(setup.step_size) is float
    assert setup.simulation.inner_step == pytest.approx(0.01)


def test_root_error_is_about_the_inner_step():
    """Euler on lambda = -1: e = ln(1 + z) / z - 1 at z = lambda h of the inner step."""
    setup = setup_plant('lti', {'integrator': 'euler', 'step_size': 0.1, 'substeps': 2})
    # z = -1 * 0.05: ln(0.95) / -0.05 - 1 = 0.025865887...
    assert setup.root_error == pytest.approx(math.log(0.95) / -0.05 - 1.0, rel=1e-9)
    assert setup.root_error == setup.accuracy.root_error


# --- what it builds ----------------------------------------------------------------------


def test_node_settings_not_given_take_their_defaults():
    """rk4, 0.01 s, one substep, zero failsafe inputs, no input function."""
    setup = setup_plant('lti', {})
    assert setup.plant == 'lti'
    assert setup.integrator.name == 'rk4'
    assert setup.step_size == 0.01 and setup.substeps == 1
    assert setup.failsafe.tolist() == [0.0] and setup.operating_input.tolist() == [0.0]
    assert setup.inputs is None
    assert setup.policy.name == 'hold'
    assert setup.simulation.model is setup.model
    assert setup.simulation.integrator is setup.integrator


def test_node_settings_are_not_model_parameters():
    """Node settings go to the integrator and policy; the model gets its own values only."""
    setup = setup_plant('tank', {'area': 2.0, 'integrator': 'rk2_heun', 'input_policy': 'hold',
                                 'publish_every': 3, 'input_timeout': 1.0,
                                 'max_catch_up_frames': 5, 'diagnostics_period': 2.0})
    assert setup.model.params['area'] == 2.0
    assert setup.integrator.name == 'rk2_heun'
    assert 'integrator' not in setup.model.params


class ZohLTI(LTI):
    """An LTI plant that prefers ``zoh`` once its ``a`` is given (as an FMU by its path)."""

    @classmethod
    def setting_defaults(cls, values=None):
        """Return ``{'integrator': 'zoh'}`` when ``values`` give ``a``."""
        return {'integrator': 'zoh'} if 'a' in (values or {}) else {}


def test_the_values_decide_the_model_preferred_defaults(monkeypatch):
    """A node setting not given takes the default the model prefers for these values."""
    monkeypatch.setitem(MODELS, 'zoh_lti', ZohLTI)
    assert setup_plant('zoh_lti', {'a': (-1.0,)}).integrator.name == 'zoh'
    assert setup_plant('zoh_lti', {}).integrator.name == 'rk4'
    assert setup_plant('zoh_lti', {'a': (-1.0,), 'integrator': 'euler'}).integrator.name == \
        'euler'


def test_open_loop_operating_input_is_the_functions_at_zero():
    """The operating input is u(0) of the input functions; inputs not given are 0."""
    setup = open_loop_setup('table', {'input_policy': 'exact'},
                            {'force': lambda t: 2.0 + t})
    assert setup.operating_input.tolist() == [2.0, 0.0]
    assert setup.operating_input.dtype == np.float64
    assert list(setup.inputs(1.5)) == [3.5, 0.0]
    assert setup.failsafe.tolist() == [0.0, 0.0]


def test_the_operating_input_is_a_float_vector():
    """Input functions giving ints: the operating input is still float64."""
    setup = setup_plant('table', {'input_policy': 'exact'},
                        inputs=lambda model: (lambda t: [1, 0]))
    assert setup.operating_input.dtype == np.float64
    assert setup.operating_input.tolist() == [1.0, 0.0]


def test_a_far_too_stiff_plant_gives_a_verdict_not_numpy_warnings():
    """An eigenvalue of -1e300 1/s overflows lambda h: a verdict (unstable), no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        setup = setup_plant('lti', {'a': (-1e300,), 'allow_unstable': True})
    assert not setup.report.stable


def test_open_loop_refuses_an_unknown_input():
    """An input function for a name the model has not: refused."""
    with pytest.raises(ValueError):
        open_loop_setup('tank', {}, {'outflow': lambda t: 1.0})
