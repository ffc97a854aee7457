"""
The node settings, ROS-free: which parameters each node declares, in which order, and why not.

The plant node declares the model's parameters, then its own settings (a
model may prefer other defaults), then per input the actuator fault
parameters; the controller node ``type``, the controller's, then its own;
the signal node its two. A ``trigger`` is ``timer`` unless set to ``event``.
"""

from dynsim_ros.control import controller_class
from dynsim_ros.models import make_model, MODELS
from dynsim_ros.models.lti import LTI
from dynsim_ros.numerics.signals import FORMS
from dynsim_ros.params.spec import Param, ParameterError
from dynsim_ros.settings import controller, plant, signal_source, trigger
import pytest


class PreferringLTI(LTI):
    """An LTI plant that prefers the ``zoh`` integrator and 4 substeps (as an FMU would)."""

    @classmethod
    def setting_defaults(cls, values=None):
        """Return the preferred node settings; ``values`` may change them."""
        return {'integrator': 'zoh', 'substeps': (values or {}).get('substeps_hint', 4)}


class ClashingLTI(LTI):
    """An LTI plant with a parameter named like a node setting."""

    @classmethod
    def parameter_specs(cls, values=None):
        """Return the LTI parameters and ``step_size``."""
        return tuple(LTI.parameters) + (Param('step_size', 1.0, 'clash'),)


class VariantLTI(LTI):
    """An LTI plant whose ``variant: big`` adds a parameter (as an FMU's path does)."""

    @classmethod
    def parameter_specs(cls, values=None):
        """Return the LTI parameters, ``variant``, and ``big_gain`` for the big variant."""
        specs = tuple(LTI.parameters) + (Param('variant', '', 'variant', kind='str'),)
        if (values or {}).get('variant') == 'big':
            specs += (Param('big_gain', 1.0, 'gain of the big variant'),)
        return specs


@pytest.fixture
def extra_plants(monkeypatch):
    """Register the test plants for one test."""
    monkeypatch.setitem(MODELS, 'preferring', PreferringLTI)
    monkeypatch.setitem(MODELS, 'clashing', ClashingLTI)
    monkeypatch.setitem(MODELS, 'variant', VariantLTI)


# --- plant node ----------------------------------------------------------------------------


def test_executable_name():
    """The plant node of ``tank`` is the console script ``tank_plant``."""
    assert plant.executable('tank') == 'tank_plant'


def test_node_parameters_without_preference_are_the_node_settings():
    """A model that prefers nothing: the node settings as they are."""
    assert plant.node_parameters('tank') == plant.NODE_PARAMETERS


def test_node_parameters_take_the_model_preferred_defaults(extra_plants):
    """Only the preferred defaults change; the values given reach the preference."""
    specs = {p.name: p for p in plant.node_parameters('preferring')}
    assert specs['integrator'].default == 'zoh' and specs['substeps'].default == 4
    assert specs['step_size'] == plant.SPECS['step_size']
    assert [p.name for p in plant.node_parameters('preferring')] == list(plant.SPECS)
    specs = {p.name: p for p in plant.node_parameters('preferring', {'substeps_hint': 7})}
    assert specs['substeps'].default == 7


def test_a_model_parameter_named_like_a_node_setting_is_refused(extra_plants):
    """The message names the plant, the parameter, every reserved name and the fix."""
    with pytest.raises(ValueError) as err:
        plant.model_parameters('clashing')
    reserved = ', '.join(list(plant.SPECS) + ['use_sim_time'])
    assert str(err.value) == ("the clashing plant's parameter 'step_size' has the name of a "
                              f'node setting ({reserved}); rename it in the model')


def test_all_parameters_model_first_then_node():
    """tank: its own parameters, then the node settings, each once."""
    names = [p.name for p in plant.all_parameters('tank')]
    model = [p.name for p in make_model('tank').parameter_specs()]
    assert names == model + list(plant.SPECS)
    assert names[0] == 'area' and names[-1] == 'diagnostics_period'


def test_parameters_that_depend_on_the_values(extra_plants):
    """The values given decide the model's parameters and the node defaults alike."""
    big = {'variant': 'big', 'big_gain': 2.0}
    assert plant.model_values('variant', big) == big
    assert plant.model_values('variant', {'big_gain': 2.0}) == {}
    names = [p.name for p in plant.all_parameters('variant', big)]
    assert names[-len(plant.SPECS) - 2:-len(plant.SPECS)] == ['variant', 'big_gain']
    assert plant.validate('variant', big)['big_gain'] == 2.0
    with pytest.raises(ParameterError):
        plant.validate('variant', {'big_gain': 2.0})
    specs = {p.name: p for p in plant.all_parameters('preferring', {'substeps_hint': 7})}
    assert specs['substeps'].default == 7


def test_model_values_keeps_only_the_model_parameters():
    """Node settings and unknown names are not the model's."""
    given = {'area': 2.0, 'step_size': 0.1, 'integrator': 'euler', 'other': 1}
    assert plant.model_values('tank', given) == {'area': 2.0}


def test_fault_parameters_per_input_with_its_unit_and_range():
    """table: six fault parameters per input, in input order, in the input's unit."""
    specs = plant.fault_parameters(make_model('table'))   # inputs force, disturbance [N]
    suffixes = ['fault', 'fault_low', 'fault_high', 'fault_rate', 'fault_width',
                'fault_effectiveness']
    assert [p.name for p in specs] == ([f'force.{s}' for s in suffixes]
                                       + [f'disturbance.{s}' for s in suffixes])
    by_name = {p.name: p for p in specs}
    # fault_low and fault_high default to the input's range, +-1e4 N.
    assert by_name['force.fault_low'].default == -1e4
    assert by_name['force.fault_high'].default == 1e4
    assert by_name['force.fault_low'].unit == 'N'
    assert by_name['disturbance.fault_rate'].unit == 'N/s'


@pytest.mark.parametrize('name, result', [
    ('inflow.fault', True), ('inflow.fault_low', True), ('inflow.fault_effectiveness', True),
    ('inflow.fault_rate', True), ('inflow.fault_width', True), ('inflow.fault_high', True),
    ('fault', False), ('inflow.faulty', False), ('inflow.fault_other', False),
    ('a.b.fault', False), ('inflow', False), ('inflow.fault.x', False),
])
def test_is_fault_parameter(name, result):
    """``<input>.fault`` or ``<input>.fault_<key>`` of an actuator fault key."""
    assert plant.is_fault_parameter(name) is result


def test_validate_gives_every_parameter():
    """Given values validated, the rest defaults; an unknown name is refused."""
    values = plant.validate('tank', {'area': 2, 'substeps': 3.0})
    assert values['area'] == 2.0 and type(values['area']) is float
    assert values['substeps'] == 3 and values['integrator'] == 'rk4'
    assert set(values) == {p.name for p in plant.all_parameters('tank')}
    with pytest.raises(ParameterError) as err:
        plant.validate('tank', {'areas': 1.0})
    assert err.value.name == 'areas'


# --- trigger -------------------------------------------------------------------------------


def test_trigger_parameter():
    """A read-only ``str`` of ``timer`` (default) or ``event``, its text naming both cases."""
    spec = trigger.trigger_parameter('a sample', 'each input sample')
    assert spec.name == 'trigger' and spec.kind == 'str' and spec.read_only
    assert spec.default == 'timer' and spec.choices == ('timer', 'event')
    assert spec.description.startswith("what starts a sample: 'timer' (every sample_time on "
                                       "the node clock) or 'event' (each input sample; ")
    assert spec.description.endswith('the node measures it and warns when it is not)')


@pytest.mark.parametrize('values, result', [
    ({'trigger': 'event'}, True), ({'trigger': 'timer'}, False), ({}, False),
])
def test_event_triggered(values, result):
    """Only ``trigger: event``; without it the default ``timer``."""
    assert trigger.event_triggered(values) is result


# --- controller node -----------------------------------------------------------------------


def test_controller_parameters_type_then_controller_then_node():
    """``type`` first, then the controller's own, then the node's (trigger last)."""
    names = [p.name for p in controller.all_parameters('pid')]
    own = [p.name for p in controller_class('pid').parameters]
    node = [p.name for p in controller.NODE_PARAMETERS]
    assert names == ['type'] + own + node
    assert names[-1] == 'trigger' and 'kp' in own


def test_controller_unknown_type_lists_the_types():
    """``unknown controller type 'x'; valid types: pid, lead_lag, transfer_function``."""
    with pytest.raises(ValueError) as err:
        controller.all_parameters('pd')
    assert str(err.value) == ("unknown controller type 'pd'; valid types: pid, lead_lag, "
                              'transfer_function')


@pytest.mark.parametrize('spec', ['', '   '])
def test_empty_setpoint_profile_is_the_topic(spec):
    """An empty (or blank) profile: no signal, the setpoint comes from its topic."""
    assert controller.setpoint_signal(spec) is None


def test_setpoint_profile_is_a_signal():
    """``step:1,3,2``: 1 before t = 2 s, 3 from then on."""
    signal = controller.setpoint_signal('step:1,3,2')
    assert signal(1.0) == 1.0 and signal(2.5) == 3.0


def test_bad_setpoint_profile_names_the_parameter_and_the_forms():
    """Not a SPEC: a ParameterError allowing '' or the signal forms."""
    with pytest.raises(ParameterError) as err:
        controller.setpoint_signal('bogus:1')
    assert (err.value.name, err.value.value) == ('setpoint_profile', 'bogus:1')
    assert err.value.allowed == f"'' (use the setpoint topic) or {FORMS}"
    assert err.value.__cause__ is None and err.value.__suppress_context__


# --- signal node ---------------------------------------------------------------------------


def test_signal_parameters():
    """The signal node declares ``profile`` and ``sample_time``."""
    assert [p.name for p in signal_source.all_parameters()] == ['profile', 'sample_time']


def test_profile_signal():
    """``ramp:1,2``: 1 + 2 t."""
    assert signal_source.profile_signal('ramp:1,2')(3.0) == 7.0


@pytest.mark.parametrize('spec', ['', 'const', 'sine:1'])
def test_bad_profile_names_the_parameter_and_the_forms(spec):
    """Not a SPEC (empty is not one here): a ParameterError listing the forms."""
    with pytest.raises(ParameterError) as err:
        signal_source.profile_signal(spec)
    assert (err.value.name, err.value.value, err.value.allowed) == ('profile', spec, FORMS)
    assert err.value.__suppress_context__
