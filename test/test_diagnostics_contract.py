"""The ROS-free diagnostics contract: status names and value text."""

import math

from dynsim_ros.runtime.diagnostics import (
    CONTROLLER, ControllerKeys, flag, input_key, number, PLANT, PlantKeys, ROLES, SensorKeys,
    SignalKeys, status_name, text)
import pytest


def test_status_names_are_the_fully_qualified_name_and_the_role():
    """``<fqn>: <role>`` for every role; an unknown role is refused."""
    assert status_name('/tank/controller', CONTROLLER) == '/tank/controller: controller'
    assert status_name('/tank', PLANT) == '/tank: plant'
    assert ROLES == ('plant', 'sensor', 'controller', 'signal', 'clock')
    with pytest.raises(ValueError, match='plant, sensor, controller, signal'):
        status_name('/x', 'actuator')


def test_every_key_is_snake_case_and_unique_per_node():
    """No spaces, units or brackets in a key; no two constants of a node share one."""
    for keys in (PlantKeys, SensorKeys, ControllerKeys, SignalKeys):
        names = [v for k, v in vars(keys).items() if k.isupper()]
        assert len(names) == len(set(names)), keys
        for name in names:
            assert name == name.lower() and name.replace('_', '').isalnum(), name
    assert input_key(PlantKeys.INPUT_AGE, 'inflow') == 'input_age.inflow'


def test_values_round_trip_through_text():
    """Floats to 6 digits, booleans, None as n/a; number() and flag() read them back."""
    assert text(0.1234567) == '0.123457'
    assert text(math.inf) == 'inf' and text(None) == 'n/a'
    assert text(-math.inf) == 'inf'                     # 'inf' for any infinite float
    assert text(True) == 'true' and text(False) == 'false' and text(3) == '3'
    values = {'a': text(2.5), 'b': text(None), 'c': text(math.inf), 'd': text(True)}
    assert number(values, 'a') == 2.5
    assert number(values, 'b') is None and number(values, 'c') is None
    assert number(values, 'missing') is None and number(values, 'd') is None
    assert flag(values, 'd') and not flag(values, 'a') and not flag(values, 'missing')
