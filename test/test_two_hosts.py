"""
Reliability across hosts: the tank loop split over two network namespaces (scripts/two_hosts.sh).

The plant runs in one namespace, the sensor, controller and the ``loop``
runner in the other, joined by a veth pair, discovery over the subnet and
UDP only.  The script needs root and ``ip netns``; where the machine does
not allow them the test says so and skips.  As in the kill tests the plant
may catch up 100 frames before it slips (a loaded 2-core machine).
"""

import os
import shutil
import subprocess

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCRIPT = os.path.join(os.path.dirname(__file__), os.pardir, 'scripts', 'two_hosts.sh')


def _why_not():
    """Return why network namespaces cannot be used here, or None."""
    if os.geteuid() != 0:
        return 'needs root for ip netns (run the test as root to include it)'
    if shutil.which('ip') is None:
        return "the 'ip' command (iproute2) is not installed"
    probe = f'dynsim_probe_{os.getpid()}'
    made = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f'ip netns add fails here: {made.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True)
    return None


def test_tank_loop_over_two_network_namespaces_is_healthy_and_meets_its_spec(tmp_path):
    """Plant in one namespace, the rest in the other: healthy run, requirements PASS."""
    reason = _why_not()
    if reason is not None:
        pytest.skip(reason)
    extra = tmp_path / 'catch_up.yaml'
    extra.write_text('/**/tank:\n  ros__parameters:\n    max_catch_up_frames: 100\n')
    out = subprocess.run(['bash', SCRIPT, 'tank', '--params-file', str(extra)],
                         capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert 'plant tank_plant in namespace' in out.stdout
    assert 'run HEALTHY' in out.stdout and 'FAIL' not in out.stdout
    assert 'PASS  overshoot < 5 %' in out.stdout
