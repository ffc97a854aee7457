"""
Documented promises of the ROS-free core that no test held before issue 21.

Each test names the one-line bug it was planted against (the bug was written,
the test failed, the bug was removed); doc/testing.md keeps the list.  The
node-side ones are in test_promises_planted_nodes.py.
"""

import cmath
import math

from dynsim_ros.models import make_model
from dynsim_ros.models.fmu import FMUModel
from dynsim_ros.numerics.advice import advise
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.sensors import SensorModel
from dynsim_ros.settings.plant_setup import setup_plant
import numpy as np
import pytest
from scipy.optimize import brentq

T = 0.1


# ------------------------------------------------------------- faults/sensor.py

def test_a_stuck_sensor_reports_its_value_when_the_sample_is_lost():
    """
    ``stuck`` keeps reporting its held value through random dropout and a delay line.

    Planted: the ``y is None`` return before the ``stuck`` branch.
    """
    sensor = SensorModel(sample_time=T, seed=3, dropout_probability=0.8, delay=2 * T)
    before = [sensor.sample(float(k)) for k in range(40)]
    reported = [y for y in before if y is not None]
    assert reported and len(reported) < 30           # some were lost, some not
    sensor.update(fault='stuck')
    after = [sensor.sample(100.0 + k) for k in range(40)]
    assert after == [reported[-1]] * 40
    assert sensor.dropped > 0                         # still lost underneath


def test_a_new_sensor_fault_kind_starts_its_count_over():
    """
    Switching ``offset`` -> ``drift`` ramps from 0 at the first drift sample.

    Planted: ``start`` keeping ``samples`` when the kind changes.
    """
    sensor = SensorModel(sample_time=T, seed=1, fault='offset', fault_offset=0.5,
                         fault_drift_rate=2.0)
    assert [sensor.sample(1.0) for _ in range(4)] == [1.5] * 4
    sensor.update(fault='drift')
    # + 2 k T, k = 0, 1, 2 from the first drift sample.
    assert [sensor.sample(1.0) for _ in range(3)] == pytest.approx([1.0, 1.2, 1.4])
    sensor.update(fault='drift', fault_drift_rate=4.0)   # same kind: the count goes on
    assert sensor.sample(1.0) == pytest.approx(1.0 + 4.0 * 3 * T)


# ---------------------------------------------------------- numerics/advice.py

TARGET = 1e-3
BANDWIDTH = 1.0   # Hz
STEP = 0.01


def _zoh_hold_gain(theta):
    """Return the input gain of ``zoh`` with held inputs: ``j theta / (e^{j theta} - 1)``."""
    return 1j * theta / (cmath.exp(1j * theta) - 1.0)


@pytest.fixture(scope='module')
def tank_advice():
    """Return the advice on the tank (a slow plant) with a 1 Hz input bandwidth."""
    model = make_model('tank')
    a = np.asarray(model.linearize()[0], dtype=float)
    return advise(model, np.linalg.eigvals(a), STEP, TARGET, 'hold', BANDWIDTH)


def test_the_recommended_step_keeps_the_input_error_within_the_target(tank_advice):
    """
    Every method's recommended step is at most its input-limited step.

    Planted: the recommendation from the root-error step alone.
    """
    judged = [m for m in tank_advice.methods
              if m.recommended_step is not None and m.input_step is not None]
    assert len(judged) >= 3
    for method in judged:
        assert method.recommended_step <= method.input_step, method.integrator
    # The tank's root error allows long steps; the 1 Hz input does not.
    zoh = next(m for m in judged if m.integrator == 'zoh')
    assert zoh.input_step < 1e-3 < STEP


def test_the_input_error_is_at_two_pi_bandwidth_step(tank_advice):
    """
    The input error is judged at ``theta = 2 pi bw h`` (Hz, not rad/s).

    Planted: ``bandwidth * step_size`` as theta.
    """
    zoh = next(m for m in tank_advice.methods if m.integrator == 'zoh')
    theta = 2.0 * math.pi * BANDWIDTH * STEP
    assert zoh.input_error == pytest.approx(_zoh_hold_gain(theta), rel=1e-9)
    # The input-limited step: |G - 1| = target at theta* = 2 pi bw h*.
    theta_star = brentq(lambda x: abs(_zoh_hold_gain(x) - 1.0) - TARGET, 1e-6, 1.0)
    assert zoh.input_step == pytest.approx(theta_star / (2.0 * math.pi * BANDWIDTH), rel=1e-3)
    best = tank_advice.best
    if best.integrator == 'zoh':
        theta_run = 2.0 * math.pi * BANDWIDTH * best.run_step(STEP)
        assert tank_advice.best_input == pytest.approx(_zoh_hold_gain(theta_run), rel=1e-9)


# --------------------------------------------------------- settings/plant_setup.py

def _lti(lam, **values):
    """Return the parameters of the one-state plant ``x' = lam x``, ``y = x``."""
    return {'a': [lam], 'b': [0.0], 'c': [1.0], 'initial_state': [1.0], **values}


def _measured_error(name, lam, h):
    """Return ``ln(zeta) / (lambda h) - 1`` of a run of ``x' = lambda x`` at step ``h``."""
    sim = Simulation(make_model('lti', _lti(lam)), make_integrator(name), make_policy('hold'), h)
    values = []
    for _ in range(40):
        sim.advance(lambda c: np.zeros(1))
        values.append(float(sim.x[0]))
    return math.log(values[-1] / values[-2]) / (lam * h) - 1.0


@pytest.mark.parametrize('integrator', ['rk4', 'euler', 'ab3'])
def test_substeps_report_the_root_error_of_the_inner_step(integrator):
    """
    ``substeps: 4`` reports the root error at ``step_size / 4``.

    Planted: the root error computed for the frame ``step_size``.
    """
    lam, h = -20.0, 0.02
    setup = setup_plant('lti', _lti(lam, integrator=integrator, step_size=h, substeps=4))
    inner = _measured_error(integrator, lam, h / 4)
    frame = _measured_error(integrator, lam, h)
    assert abs(inner) < 0.5 * abs(frame)           # the two differ a lot
    assert setup.root_error == pytest.approx(abs(inner), rel=1e-6)


# ---------------------------------------------------------------- models/fmu.py

@pytest.mark.parametrize('variant, integrator', [
    ('clock_start2', 'rk4'), ('clock_start2_cs', 'fmu_cosimulation')])
def test_fmu_time_counts_from_the_start_time(fmus, variant, integrator):
    """
    An FMU with ``startTime = 2`` sees FMU time 2 + t at simulated time t.

    Its ``spill`` output is the FMU's time (test/fmus/tank.c, SPILL_IS_TIME).
    Planted: FMU time without ``startTime`` (Model Exchange and Co-Simulation).
    """
    model = FMUModel(fmu_path=fmus[variant])
    assert model.description.start_time == 2.0
    spill = model.output_names.index('spill')
    sim = Simulation(model, make_integrator(integrator), make_policy('hold'), 0.25)
    assert model.g(0.0, sim.x, np.zeros(1))[spill] == pytest.approx(2.0)
    for _ in range(4):
        sim.advance(lambda c: np.zeros(1))
    assert sim.t == pytest.approx(1.0)
    assert model.g(sim.t, sim.x, np.zeros(1))[spill] == pytest.approx(3.0)
