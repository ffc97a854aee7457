"""
``loop_host``: a plant and a sensor in one process, remapped per node; bad arguments exit 2.

The installed ``loop_host`` runs ``tank_plant`` and ``sensor`` in ``/lh``
with the sensor's input remapped onto the tank's level (``-r
sensor:input:=level``, a remap of that node only); the test reads the
measurement, which only that remap can feed, and stops the host with SIGINT
(exit status 0).  ``loop --clock lockstep`` runs its nodes so: its equality
with ``--offline`` is ``test/test_loop_clock.py``.
"""

import signal
import subprocess

from conftest import installed
from plant_harness import spin_until
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64

pytestmark = pytest.mark.ros


def test_plant_and_sensor_in_one_process(tmp_path):
    """The sensor measures the plant's level through its own remap; SIGINT exits 0."""
    params = tmp_path / 'params.yaml'
    params.write_text('/lh/tank:\n  ros__parameters:\n    initial_level: 0.25\n')
    proc = subprocess.Popen(
        [installed('loop_host'), 'tank_plant', 'sensor', '--ros-args', '-r', '__ns:=/lh',
         '-r', 'sensor:input:=level', '--params-file', str(params)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rclpy.init()
    node = Node('loop_host_probe')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    got = []
    node.create_subscription(Float64, '/lh/measurement', lambda m: got.append(m.data), 10)
    try:
        spin_until(executor, lambda: len(got) >= 3 or proc.poll() is not None, 30.0,
                   'measurements')
        assert proc.poll() is None
        assert got[-1] == pytest.approx(0.25, abs=0.05)
        names = {n for n, ns in node.get_node_names_and_namespaces() if ns == '/lh'}
        assert {'tank', 'sensor'} <= names
    finally:
        executor.shutdown(timeout_sec=0.0)
        node.destroy_node()
        rclpy.shutdown()
        exited_early = proc.poll() is not None
        proc.send_signal(signal.SIGINT)
        status, err = proc.wait(15), proc.stderr.read()
    assert not exited_early and status == 0 and 'Traceback' not in err, err


@pytest.mark.parametrize('args, words', [
    ([], 'no EXECUTABLE'),
    (['boat_plant'], "unknown executable 'boat_plant'"),
    (['sensor', 'sensor'], 'given twice'),
    (['sensor', '--ros-args', '-p', 'sample_time:=-1.0'], 'sensor: '),
])
def test_bad_arguments_are_one_error_line(args, words):
    """Exit status 2 with one ``loop_host: error:`` line naming the problem."""
    out = subprocess.run([installed('loop_host'), *args], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('loop_host: error:'), out.stderr
    assert words in lines[0]
