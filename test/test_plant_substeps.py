"""
The plant node with ``substeps`` under a test clock equals ``simulate --step-size h/k``.

The node publishes every frame of step ``h``; each frame is integrated in
``k`` steps of ``h / k``.  The reference is the installed ``simulate`` at the
finer step with the same step input (at a frame boundary, ``hold``), read at
every ``k``-th row: equal to 1e-12.
"""

import csv
import io
import subprocess

from conftest import installed
import numpy as np
from plant_harness import Harness
import pytest
import rclpy
from test_plant_node import drive

pytestmark = pytest.mark.ros

FRAMES = 30

#: plant, integrator, step h [s], substeps k, input, value before and from frame 6.
CASES = [('table', 'rk4', 0.02, 4, 'force', 0.0, 40.0),
         ('tank', 'ab3', 0.5, 5, 'inflow', 1e-3, 2e-2)]


@pytest.fixture(scope='module', autouse=True)
def ros():
    """Initialise rclpy for this module."""
    rclpy.init()
    yield
    rclpy.shutdown()


def _simulate(plant, integrator, step, duration, spec, substeps=1):
    """Return the CSV columns of an installed ``simulate`` run."""
    out = subprocess.run(
        [installed('simulate'), plant, '--integrator', integrator, '--input-policy', 'hold',
         '--step-size', repr(step), '--duration', repr(duration), '--input', spec,
         '--substeps', str(substeps)], capture_output=True, text=True, timeout=60, check=True)
    rows = list(csv.reader(io.StringIO(out.stdout)))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize('plant,integrator,h,k,name,before,after', CASES,
                         ids=[f'{c[0]}-{c[1]}-k{c[3]}' for c in CASES])
def test_substeps_equal_the_finer_step(plant, integrator, h, k, name, before, after):
    """States at the frame times equal simulate at h/k; k = 1 does not."""
    harness = Harness(plant, {'integrator': integrator, 'step_size': h, 'substeps': k})
    try:
        drive(harness, {name: {0: before, 6: after}}, h, FRAMES)
        got = np.array(harness.positions())
    finally:
        harness.close()
    spec = f'{name}=step:{before!r},{after!r},{6 * h!r}'
    header, fine = _simulate(plant, integrator, h / k, FRAMES * h, spec)
    states = [header.index(s) for s in harness.node.state_names]
    expected = fine[::k][:, states]
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    # simulate --substeps gives the same rows; without sub-steps the numbers differ.
    _, coarse_sub = _simulate(plant, integrator, h, FRAMES * h, spec, substeps=k)
    np.testing.assert_allclose(coarse_sub[:, states], expected, rtol=0, atol=1e-12)
    _, coarse = _simulate(plant, integrator, h, FRAMES * h, spec)
    assert np.abs(coarse[:, states] - expected).max() > 1e-9


def test_stability_uses_the_inner_step():
    """Euler at 0.1 s on the table is unstable; two sub-steps of 0.05 s are not."""
    with pytest.raises(Exception, match='step_size'):
        Harness('table', {'integrator': 'euler', 'step_size': 0.1})
    harness = Harness('table', {'integrator': 'euler', 'step_size': 0.1, 'substeps': 2})
    try:
        assert harness.node.simulation.inner_step == 0.05
    finally:
        harness.close()
