"""
Finite physical input ranges, and a frame made not finite by an input that passed them.

Core tests pin each plant's default range and its ``max_<input>``
parameter; the frame guard is checked on an explicit-Euler ``lti`` whose
frames are written out by hand.  The DDS tests run the plant node under a
test clock (``plant_harness``): one sample of 1e308 must not stop it.
"""

import math

from dynsim_ros.models import MODELS
from dynsim_ros.models.lti import LTI
from dynsim_ros.models.tank import Tank
from dynsim_ros.numerics.integrators import HOST_INTEGRATORS, make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.params.spec import ParameterError
from dynsim_ros.runtime.frame_guard import advance_guarded, outputs_guarded
from dynsim_ros.runtime.input_stream import InputStream
import numpy as np
from plant_harness import Harness, T0
import pytest

#: Every input of every plant: (plant, input, default range, parameter).
DEFAULT_RANGES = [
    ('tank', 'inflow', (0.0, 10.0), 'max_inflow'),
    ('two_tank', 'inflow1', (0.0, 10.0), 'max_inflow1'),
    ('two_tank', 'inflow2', (0.0, 10.0), 'max_inflow2'),
    ('table', 'force', (-1e4, 1e4), 'max_force'),
    ('table', 'disturbance', (-1e4, 1e4), 'max_disturbance'),
    ('aircraft_pitch', 'elevator_cmd', (-math.pi / 2, math.pi / 2), 'max_elevator_cmd'),
]


@pytest.mark.parametrize('plant, name, expected, param', DEFAULT_RANGES)
def test_every_input_has_a_finite_default_range_set_by_its_max_parameter(
        plant, name, expected, param):
    """The default range is finite; ``max_<input>`` moves its upper end (and the lower one)."""
    cls = MODELS[plant]
    assert cls().input_range(name) == pytest.approx(expected)
    low, high = cls(**{param: 0.5}).input_range(name)
    assert high == 0.5 and low == (0.0 if expected[0] == 0.0 else -0.5)
    with pytest.raises(ParameterError, match=param):
        cls(**{param: 0.0})
    with pytest.raises(ParameterError, match=param):
        cls(**{param: math.inf})


#: The built-in plants (an ``fmu`` plant's inputs take the FMU's own min and max).
BUILT_IN = ('tank', 'two_tank', 'table', 'aircraft_pitch', 'lti')


def test_every_plant_input_is_covered():
    """No input of a built-in plant is left unbounded, and every one is in the table above."""
    assert {p for p, *_ in DEFAULT_RANGES} | {'lti'} == set(BUILT_IN)
    for name in BUILT_IN:
        cls = MODELS[name]
        model = cls()
        for name in model.input_names:
            assert all(math.isfinite(v) for v in model.input_range(name)), (cls.name, name)


def test_lti_max_inputs_one_per_input():
    """``max_inputs``: empty means 1e6 each; otherwise one positive number per input."""
    two = {'a': [-1.0], 'b': [1.0, 1.0], 'c': [1.0], 'input_names': ['u', 'w']}
    assert LTI(**two).input_range('w') == (-1e6, 1e6)
    model = LTI(**two, max_inputs=[2.0, 3.0])
    assert model.input_range('u') == (-2.0, 2.0) and model.input_range('w') == (-3.0, 3.0)
    with pytest.raises(ParameterError, match='max_inputs.*length 2'):
        LTI(**two, max_inputs=[2.0])
    with pytest.raises(ParameterError, match='max_inputs'):
        LTI(**two, max_inputs=[2.0, -1.0])


def test_sample_of_1e308_is_refused_by_the_tank_range():
    """The issue's case: finite, but far beyond any valve."""
    tank = Tank()
    stream = InputStream(['inflow'], [tank.input_range('inflow')])
    assert 'outside the allowed range [0, 10]' in stream.offer('inflow', 1e308, 0)
    assert stream.rejected['inflow'] == 1 and stream.latest('inflow') is None


HUGE_B = 1e305
H = 0.1
H_NS = 100_000_000


def huge_gain_sim():
    """Return an explicit-Euler ``x' = -x + 1e305 u`` with held inputs, ``x(0) = 0``."""
    model = LTI(a=[-1.0], b=[HUGE_B], c=[1.0])
    return Simulation(model, make_integrator('euler'), make_policy('hold'), H)


def test_frame_guard_refuses_the_sample_that_overflows_and_keeps_the_good_one():
    """An input of 1e-305 is fine, 1e5 overflows: that frame runs with 1e-305, 1e5 is refused."""
    sim = huge_gain_sim()
    stream = InputStream(['u'], [sim.model.input_range('u')])
    good = np.zeros(1)
    assert stream.offer('u', 1e-305, 0) is None
    ok, refused = advance_guarded(sim, stream, 0, H_NS, good)
    assert ok and refused == []
    # Euler: x1 = x0 + h (-x0 + b u) = 0.1 * 1e305 * 1e-305.
    assert sim.x[0] == pytest.approx(0.1, rel=1e-12)
    good = stream.sample(0)
    assert stream.offer('u', 1e5, H_NS // 2) is None       # in range: 1e5 < 1e6
    ok, refused = advance_guarded(sim, stream, H_NS, H_NS, good)
    assert ok and refused == [('u', 1e5)]
    assert sim.n == 2
    assert sim.x[0] == pytest.approx(0.1 + H * (-0.1 + 1.0), rel=1e-12)
    assert stream.rejected['u'] == 1 and stream.accepted['u'] == 1
    assert stream.sample(2 * H_NS)[0] == 1e-305              # the previous sample stays
    # A later sample is taken as usual.
    assert stream.offer('u', 0.0, 2 * H_NS + 1) is None
    assert stream.sample(3 * H_NS)[0] == 0.0


def test_frame_guard_outputs_refuse_the_overflowing_sample():
    """``y = C x + D u`` with D = 1e305: the output frame is recomputed with the good input."""
    model = LTI(a=[-1.0], b=[1.0], c=[1.0], d=[HUGE_B], initial_state=[2.0])
    sim = Simulation(model, make_integrator('euler'), make_policy('hold'), H)
    stream = InputStream(['u'], [model.input_range('u')])
    stream.offer('u', 1e5, 0)
    u, y, dx, refused = outputs_guarded(sim, stream, 0, np.zeros(1))
    assert refused == [('u', 1e5)] and u[0] == 0.0
    assert y[0] == 2.0 and dx[0] == -2.0


@pytest.mark.parametrize('method', sorted(HOST_INTEGRATORS))
def test_snapshot_restore_gives_the_frame_as_if_never_tried(method):
    """A frame tried with one input, restored and run with another equals running it once."""
    model = LTI(a=[-1.0], b=[1.0], c=[1.0], initial_state=[1.0])

    def sim():
        return Simulation(model, make_integrator(method), make_policy('hold'), H)
    tried, straight = sim(), sim()
    for n in range(4):              # past a multistep method's start
        tried.advance(lambda c: [0.5])
        straight.advance(lambda c: [0.5])
    snapshot = tried.snapshot()
    tried.advance(lambda c: [1e5])
    tried.restore(snapshot)
    for u in (0.25, 0.75):
        tried.advance(lambda c, u=u: [u])
        straight.advance(lambda c, u=u: [u])
    assert tried.n == straight.n and list(tried.x) == list(straight.x)


def test_model_divergence_is_not_blamed_on_the_inputs():
    """A state that overflows with the good inputs too is the model's: nothing is refused."""
    model = LTI(a=[1e300], b=[1.0], c=[1.0], initial_state=[1e10])
    sim = Simulation(model, make_integrator('euler'), make_policy('hold'), H)
    stream = InputStream(['u'], [model.input_range('u')])
    ok, refused = advance_guarded(sim, stream, 0, H_NS, np.zeros(1))
    assert not ok and refused == []
    assert stream.rejected['u'] == 0


# ----------------------------------------------------------------- real DDS


def run_frames(harness, first, last, h_ns):
    """Publish frames ``first..last`` of the harness's plant."""
    for k in range(first, last + 1):
        harness.frame(T0 + k * h_ns)


@pytest.mark.ros
def test_tank_refuses_1e308_and_keeps_publishing(ros_module):
    """One sample of 1e308 on inflow is refused and counted; the plant keeps its level."""
    area, resistance = 0.01, 400.0
    tank = Harness('tank', {'area': area, 'resistance': resistance, 'initial_level': 0.1,
                            'integrator': 'zoh', 'step_size': H, 'diagnostics_period': 0.1})
    try:
        tank.set_input('inflow', 1e-3)
        run_frames(tank, 0, 2, H_NS)
        tank.set_input('inflow', 1e308)
        run_frames(tank, 3, 6, H_NS)
        assert tank.node.inputs.rejected['inflow'] == 1
        decay = math.exp(-H / (area * resistance))
        expected = [0.1]
        for _ in range(6):
            expected.append(decay * expected[-1] + resistance * (1 - decay) * 1e-3)
        assert [p[0] for p in tank.positions()] == pytest.approx(expected, abs=1e-12, rel=0)
        start = len(tank.diagnostics)
        tank.spin_until(lambda: len(tank.diagnostics) >= start + 2, what='diagnostics')
        values = {kv.key: kv.value for kv in tank.diagnostics[-1].values}
        assert values['mode'] == 'running' and values['fault'] == ''
        assert values['input_rejected.inflow'] == '1'
    finally:
        tank.close()


@pytest.mark.ros
def test_lti_overflowing_sample_is_refused_not_a_fault(ros_module):
    """In range but overflowing (b = 1e305, u = 1e5): refused, the plant keeps running."""
    lti = Harness('lti', {'a': [-1.0], 'b': [HUGE_B], 'c': [1.0], 'integrator': 'euler',
                          'step_size': H, 'diagnostics_period': 0.1})
    try:
        lti.set_input('u', 1e-305)
        run_frames(lti, 0, 1, H_NS)
        lti.set_input('u', 1e5)
        run_frames(lti, 2, 4, H_NS)
        assert lti.node.inputs.rejected['u'] == 1
        expected = [0.0]
        for _ in range(4):
            expected.append(expected[-1] + H * (-expected[-1] + 1.0))
        assert [p[0] for p in lti.positions()] == pytest.approx(expected, rel=1e-9)
        start = len(lti.diagnostics)
        lti.spin_until(lambda: len(lti.diagnostics) >= start + 2, what='diagnostics')
        values = {kv.key: kv.value for kv in lti.diagnostics[-1].values}
        assert values['mode'] == 'running' and values['input_rejected.u'] == '1'
    finally:
        lti.close()
