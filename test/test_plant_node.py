"""
The plant node under a test-controlled clock equals the offline run, frame for frame.

Each plant runs in-process with ``use_sim_time``; the test publishes
``/clock`` one frame at a time and changes the inputs only between frames
(after the clock has passed every sample time of the frame), waiting each
time until the node has the new value.  The reference is
:func:`dynsim_ros.numerics.open_loop.run` of the same plant setup (integrator, step
size, policy) and piecewise-constant input sequence.
"""

from dynsim_ros.numerics import open_loop
from dynsim_ros.settings.plant_setup import open_loop_setup
import numpy as np
from plant_harness import drive, Harness, piecewise, T0
import pytest
import rclpy

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Initialise rclpy for this module."""
    rclpy.init()
    yield
    rclpy.shutdown()


LTI = {'a': [0.0, 1.0, -4.0, -0.4], 'b': [0.0, 1.0], 'c': [1.0, 0.5], 'd': [0.5],
       'state_names': ['p', 'v'], 'input_names': ['f'], 'output_names': ['y'],
       'initial_state': [0.1, 0.0]}

#: plant, model parameters, integrator, policy, step size, {input: {frame: value}}.
CASES = [
    ('tank', {'area': 0.01, 'resistance': 400.0, 'max_level': 0.4, 'initial_level': 0.05},
     'rk4', 'hold', 0.05, {'inflow': {0: 2e-4, 10: 1e-3, 25: 0.0}}),
    ('tank', {'area': 0.01, 'outflow_model': 'sqrt', 'discharge_coefficient': 1.5e-3,
              'max_level': 0.5, 'initial_level': 0.3},
     'rk3_rt', 'subframe', 0.05, {'inflow': {0: 1e-3, 12: 0.0, 20: 5e-3}}),
    ('two_tank', {'area1': 0.01, 'area2': 0.01, 'resistance12': 200.0, 'resistance2': 400.0},
     'ab3', 'hold', 0.05, {'inflow1': {0: 1e-3, 20: 2e-4}, 'inflow2': {5: 5e-4}}),
    ('two_tank', {'coupling': 'non_interacting', 'initial_level1': 0.2},
     'rk4', 'extrapolate_quadratic', 0.05, {'inflow1': {0: 1e-3, 8: 0.0, 12: 2e-3}}),
    ('table', {}, 'euler', 'hold', 0.01, {'force': {0: 53.37866}}),
    ('table', {}, 'rk2_midpoint', 'subframe', 0.01,
     {'force': {0: 0.0, 3: 53.37866, 30: 10.0}, 'disturbance': {15: -5.0}}),
    ('aircraft_pitch', {}, 'rk4', 'extrapolate_linear', 0.02,
     {'elevator_cmd': {0: 0.0, 2: 0.1, 20: -0.05}}),
    ('lti', LTI, 'rtam2', 'subframe', 0.02, {'f': {0: 1.0, 10: -1.0, 25: 0.0}}),
    ('lti', LTI, 'zoh', 'delay', 0.02, {'f': {0: 1.0, 10: -1.0}}),
]

FRAMES = 36


@pytest.mark.parametrize('plant,params,integrator,policy,h,inputs', CASES,
                         ids=[f'{c[0]}-{c[2]}-{c[3]}' for c in CASES])
def test_trajectory_equals_offline(plant, params, integrator, policy, h, inputs):
    """States, derivatives, outputs and stamps equal the offline run to 1e-12."""
    harness = Harness(plant, {**params, 'integrator': integrator, 'input_policy': policy,
                              'step_size': h})
    try:
        drive(harness, inputs, h, FRAMES)
        topics = harness.node.value_topics
        harness.spin_until(lambda: all(len(harness.values[n]) >= FRAMES + 1 for n in topics),
                           what='every value topic')
        functions = {name: piecewise(changes, h) for name, changes in inputs.items()}
        setup = open_loop_setup(plant, {**params, 'integrator': integrator,
                                        'input_policy': policy, 'step_size': h}, functions)
        model = setup.model
        t, states, outputs = open_loop.run(setup, FRAMES * h)
        h_ns = round(h * 1e9)
        assert harness.stamps() == [T0 + k * h_ns for k in range(FRAMES + 1)]
        got = np.array(harness.positions())
        assert got.shape == states.shape
        np.testing.assert_allclose(got, states, rtol=0, atol=1e-12)
        assert np.abs(states[-1] - states[0]).max() > 1e-6, 'the test input moved nothing'
        u = open_loop.input_function(model, functions)
        velocity = np.array([list(m.velocity) for m in harness.states])
        expected = np.array([model.f(t[k], states[k], u(t[k])) for k in range(FRAMES + 1)])
        np.testing.assert_allclose(velocity, expected, rtol=0, atol=1e-12)
        for i, name in enumerate(model.output_names):
            np.testing.assert_allclose(harness.values[name][:FRAMES + 1], outputs[:, i],
                                       rtol=0, atol=1e-12, err_msg=name)
        for i, name in enumerate(model.state_names):
            if name not in model.output_names:
                np.testing.assert_allclose(harness.values[name][:FRAMES + 1], states[:, i],
                                           rtol=0, atol=1e-12, err_msg=name)
        assert [m.name for m in harness.states[:1]] == [list(model.state_names)]
    finally:
        harness.close()
