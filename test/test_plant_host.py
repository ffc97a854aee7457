"""
``plant_host``: two plants in one process behave as two plant processes would.

The installed ``plant_host`` runs ``table:/h1`` and ``tank:/h2`` with one
parameters file (a ``/h1/table`` block, a ``/**/tank`` block and a bare
``tank:`` key); the test drives the tank's input, reads both plants'
topics, calls their services, reads each one's diagnostics and stops the
host with SIGINT (exit status 0).  Bad specs are one error line, status 2.
"""

import signal
import subprocess

from conftest import installed
from diagnostic_msgs.msg import DiagnosticArray
from plant_harness import spin_until
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

pytestmark = [pytest.mark.ros, pytest.mark.usefixtures('ros_module')]

PARAMS = """\
/h1/table:
  ros__parameters:
    step_size: 0.02
    initial_position: 0.05
/**/tank:
  ros__parameters:
    area: 0.01
    resistance: 400.0
tank:
  ros__parameters:
    initial_level: 0.25
"""


def test_two_plants_in_one_host(tmp_path):
    """Topics, parameters by key, services and diagnostics per plant; SIGINT exits 0."""
    path = tmp_path / 'host.yaml'
    path.write_text(PARAMS)
    proc = subprocess.Popen([installed('plant_host'), 'table:/h1', 'tank:h2', '--ros-args',
                             '--params-file', str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    node = Node('plant_host_test')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    states = {'/h1': [], '/h2': []}
    levels, diagnostics = [], {}
    try:
        for ns in states:
            node.create_subscription(JointState, f'{ns}/state', states[ns].append, 100)
        node.create_subscription(Float64, '/h2/level', lambda m: levels.append(m.data), 100)

        def on_diagnostics(msg):
            for status in msg.status:
                diagnostics[status.name] = (status.hardware_id,
                                            {kv.key: kv.value for kv in status.values})
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
        inflow = node.create_publisher(Float64, '/h2/inflow', 10)
        resets = {ns: node.create_client(Trigger, f'{ns}/reset') for ns in states}
        pause = node.create_client(SetBool, '/h1/pause')

        def until(condition, what, timeout=20.0):
            if proc.poll() is not None:
                raise AssertionError(f'plant_host exited: {proc.communicate()[1]}')
            spin_until(executor, condition, timeout, what, step=0.01)

        until(lambda: all(states.values()) and len(diagnostics) >= 2
              and all(c.service_is_ready() for c in resets.values()), 'both plants')
        names = set(node.get_node_names_and_namespaces())
        assert {('table', '/h1'), ('tank', '/h2')} <= names
        # The parameters file reached each node by its key.
        assert list(states['/h1'][0].name) == ['position', 'velocity']
        assert list(states['/h2'][0].name) == ['level']
        until(lambda: '/h1/table: plant' in diagnostics and '/h2/tank: plant' in diagnostics,
              "each plant's own diagnostics")
        hw, table = diagnostics['/h1/table: plant']
        assert hw == 'table' and table['step_size'] == '0.02' and table['plant'] == 'table'
        hw, tank = diagnostics['/h2/tank: plant']
        assert hw == 'tank' and tank['step_size'] == '0.01' and tank['mode'] == 'running'
        # Services of each plant: reset restarts its state only.
        future = resets['/h1'].call_async(Trigger.Request())
        until(future.done, 'the table reset')
        assert future.result().success and 'table' in future.result().message
        before = len(states['/h1'])
        until(lambda: len(states['/h1']) > before + 2, 'table frames after reset')
        assert abs(states['/h1'][before + 1].position[0] - 0.05) < 0.01
        future = pause.call_async(SetBool.Request(data=True))
        until(future.done, 'the table pause')
        assert future.result().message == 'paused'
        # The tank's reset takes it to the bare key's initial level (0.25 m).
        count = len(states['/h2'])
        future = resets['/h2'].call_async(Trigger.Request())
        until(future.done, 'the tank reset')
        assert future.result().success and 'tank' in future.result().message
        until(lambda: len(states['/h2']) > count + 2, 'tank frames after reset')
        assert min(abs(m.position[0] - 0.25) for m in states['/h2'][count:]) < 0.005
        # The tank runs on and follows its input while the table is paused.
        count = len(states['/h2'])
        level = levels[-1]
        for _ in range(3):
            inflow.publish(Float64(data=0.01))
        until(lambda: len(levels) > 20 and levels[-1] > level + 1e-3, 'the tank filling')
        assert len(states['/h2']) > count
    finally:
        node.destroy_node()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert proc.returncode == 0, err
    assert 'Traceback' not in err


@pytest.mark.parametrize('args, words', [
    ([], 'no PLANT:NAMESPACE'),
    (['boat:/x'], "unknown plant 'boat'"),
    (['table:/x', 'table:x'], 'given twice'),
    (['table:/x', '--ros-args', '-r', '__ns:=/y'], 'rename every node'),
    (['table:/x', '--ros-args', '-r', '__node:=z'], "'-r __node:=z' would rename every node"),
    (['table:/x', '--ros-args', '--remap', '__name:=z'], 'rename every node'),
    (['table:/x', '--ros-args', '-r', 'table:__node:=z'], 'rename every node'),
    (['table:/x', 'tank:/y', '--ros-args', '-p', 'substeps:=0'], '/x/table'),
])
def test_bad_arguments_are_one_error_line(args, words):
    """Exit status 2 with one ``plant_host: error:`` line naming the problem."""
    out = subprocess.run([installed('plant_host'), *args], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('plant_host: error:'), out.stderr
    assert words in lines[0]
