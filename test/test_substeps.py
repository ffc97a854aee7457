"""Sub-stepping: a frame of k sub-steps against k frames of step h / k."""

from dynsim_ros.models import make_model
from dynsim_ros.numerics.integrators import HOST_INTEGRATORS, make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.signals import Signal
from dynsim_ros.numerics.simulation import Simulation
import numpy as np
import pytest

H, K, FRAMES = 0.02, 5, 40


LEVELS = {'table': (5.0, 20.0), 'tank': (5e-5, 2e-4)}


def _held(plant, n):
    """Return the first input of frame ``n``: constant over the frame, stepping at frame 7."""
    return LEVELS[plant][1] if n >= 7 else LEVELS[plant][0]


def _run(model, name, policy, h, frames, sample, substeps=1):
    """Return the states of ``frames`` frames (and the start)."""
    sim = Simulation(model, make_integrator(name), policy, h, substeps=substeps)
    states = [sim.x.copy()]
    for n in range(frames):
        sim.advance(lambda c, n=n: sample(n, c))
        states.append(sim.x.copy())
    return np.array(states)


#: Every integrator on the linear table, and on the nonlinear tank all but zoh.
CASES = [(n, p) for n in HOST_INTEGRATORS for p in LEVELS if (n, p) != ('zoh', 'tank')]


@pytest.mark.parametrize('name, plant', CASES)
def test_hold_substeps_equal_the_finer_step_at_frame_times(name, plant):
    """Hold, input changing at frame boundaries: k sub-steps == k frames of h / k."""
    model = make_model(plant)
    m = len(model.input_names)

    def coarse(n, c):
        return np.resize(_held(plant, n), m)

    def fine(n, c):
        return np.resize(_held(plant, n // K), m)
    got = _run(model, name, make_policy('hold'), H, FRAMES, coarse, K)
    want = _run(make_model(plant), name, make_policy('hold'), H / K, FRAMES * K, fine)[::K]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
    if plant == 'table' and name != 'zoh':  # zoh: exact at any step, nothing to see
        plain = _run(make_model(plant), name, make_policy('hold'), H, FRAMES, coarse)
        assert np.abs(plain - want).max() > 1e-12


@pytest.mark.parametrize('name', ['rk4', 'rk2_heun', 'ab3', 'rtam2'])
def test_exact_substeps_equal_the_finer_step(name):
    """Exact policy, a sine input: the stage times are those of the finer step."""
    signal = Signal('sine:0,1,3')
    u = lambda t: np.array([signal(t), 0.0])  # noqa: E731
    got = _run(make_model('table'), name, make_policy('exact', u), H, FRAMES, None, K)
    want = _run(make_model('table'), name, make_policy('exact', u), H / K, FRAMES * K,
                None)[::K]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize('name', ['rk3_rt', 'ab2', 'rtam2', 'rk2_midpoint'])
def test_subframe_samples_at_every_inner_stage(name):
    """
    Subframe asks for the inner stage times, and the stages use the samples taken there.

    The samples are ``sin(3 t)`` at the asked time, so a run must equal the ``exact``
    policy at the finer step ``H / K``, whose stages read ``sin(3 t)`` at their own
    times; a stage that used another stage's sample (or the frame start's) would not.
    """
    taken = []

    def sample(n, c):
        taken.append(c)
        return np.array([np.sin(3.0 * (n + c) * H), 0.0])
    sim = Simulation(make_model('table'), make_integrator(name), make_policy('subframe'), H,
                     substeps=K)
    stage_times = make_integrator(name).stage_times
    sim.advance(lambda c: sample(0, c))
    for j in range(K):
        for c in stage_times:
            assert (j + c) / K in taken
    got = _run(make_model('table'), name, make_policy('subframe'), H, FRAMES, sample, K)
    u = lambda t: np.array([np.sin(3.0 * t), 0.0])  # noqa: E731
    want = _run(make_model('table'), name, make_policy('exact', u), H / K, FRAMES * K,
                None)[::K]
    scale = np.abs(want).max()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    held = _run(make_model('table'), name, make_policy('hold'), H, FRAMES, sample, K)
    assert np.abs(held - want).max() > 1e-9 * scale      # the stage samples matter


def test_substeps_must_be_a_whole_number():
    """0, 1.5 and True are refused with the value in the message."""
    for bad in (0, 1.5, True, -2):
        with pytest.raises(ValueError, match='substeps'):
            Simulation(make_model('tank'), make_integrator('rk4'), make_policy('hold'), H,
                       substeps=bad)


def test_loop_offline_takes_substeps_from_the_plant_block(tmp_path):
    """The offline loop: the plant block's substeps reach the simulation and the output."""
    from dynsim_ros.loop import offline
    from dynsim_ros.loop.scenario import load_scenario
    extra = tmp_path / 'substeps.yaml'
    extra.write_text('/table/table:\n  ros__parameters:\n    integrator: euler\n'
                     '    substeps: 8\n')
    euler = tmp_path / 'euler.yaml'
    euler.write_text('/table/table:\n  ros__parameters:\n    integrator: euler\n')
    plain = load_scenario('table', params_files=[str(euler)], duration=1.0)
    fine = load_scenario('table', params_files=[str(extra)], duration=1.0)
    assert offline.plant_setup(fine).simulation.substeps == 8
    assert offline.plant_setup(plain).simulation.substeps == 1
    a, b = offline.run(plain).output, offline.run(fine).output
    np.testing.assert_array_equal(a.t, b.t)
    # Euler at 0.01 s against eight sub-steps of 1.25 ms: visibly different, same response.
    assert 1e-6 < np.abs(a.v - b.v).max() < 0.1 * np.abs(b.v).max()
