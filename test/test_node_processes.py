"""Stopping a run's node processes (loop.online.processes): together, within one timeout."""

import pathlib
import signal
import subprocess
import sys
import time
import types

from dynsim_ros.loop.online.processes import descendants, kill_tree, NodeProcess, stop_all

#: A process that takes ``delay`` s to exit after SIGINT (as a node finishing a callback).
SLOW_EXIT = """
import signal, sys, time
delay = float(sys.argv[1])
signal.signal(signal.SIGINT, lambda *_: (time.sleep(delay), sys.exit(0)))
print('ready', flush=True)
while True:
    time.sleep(0.05)
"""


def _started(tmp_path, delays):
    procs = [NodeProcess(types.SimpleNamespace(name=f'node{i}'),
                         [sys.executable, '-c', SLOW_EXIT, str(delay)], tmp_path)
             for i, delay in enumerate(delays)]
    deadline = time.monotonic() + 30
    while not all('ready' in p.output_tail() for p in procs):
        assert time.monotonic() < deadline, 'the test processes did not start'
        time.sleep(0.05)
    return procs


def test_processes_are_stopped_together_not_one_after_another(tmp_path):
    procs = _started(tmp_path, [3.0, 3.0, 3.0])
    began = time.monotonic()
    codes = stop_all(procs, timeout=20.0)
    took = time.monotonic() - began
    assert codes == {'node0': 0, 'node1': 0, 'node2': 0}
    assert took < 8.0, f'{took:.1f} s: the exits were waited for one after another (9 s)'


def test_one_timeout_is_shared_and_a_process_still_running_is_killed(tmp_path):
    procs = _started(tmp_path, [0.0, 60.0, 60.0, 60.0])
    began = time.monotonic()
    codes = stop_all(procs, timeout=3.0)
    took = time.monotonic() - began
    assert codes == {'node0': 0, 'node1': None, 'node2': None, 'node3': None}
    assert all(p.exited() is not None for p in procs)
    assert took < 6.0, f'{took:.1f} s: the timeout was not shared (3 s each: 9 s)'


#: A process that never stops: our stop handlers note the request, nothing ends the loop.
STUCK = """
import time
from dynsim_ros.nodes import stop
stop.install()
print('ready', flush=True)
def stuck_in_teardown():
    while True:
        time.sleep(0.05)
stuck_in_teardown()
"""


def test_a_process_that_does_not_stop_prints_its_stack_before_the_kill(tmp_path):
    proc = NodeProcess(types.SimpleNamespace(name='stuck'), [sys.executable, '-c', STUCK],
                       tmp_path)
    deadline = time.monotonic() + 30
    while 'ready' not in proc.output_tail():
        assert time.monotonic() < deadline, 'the test process did not start'
        time.sleep(0.05)
    assert stop_all([proc], timeout=1.0) == {'stuck': None}
    log = proc.output_tail(lines=50)
    assert 'most recent call first' in log and 'stuck_in_teardown' in log, log


#: A process that starts a child (as ros2 launch or loop starts nodes) and prints its pid.
PARENT = """
import subprocess, sys, time
child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])
print(child.pid, flush=True)
time.sleep(600)
"""


def test_kill_tree_kills_the_processes_a_killed_parent_started(tmp_path):
    with open(tmp_path / 'parent.log', 'w+') as log:
        parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=log)
        deadline = time.monotonic() + 30
        while not (tmp_path / 'parent.log').read_text().strip():
            assert time.monotonic() < deadline, 'the test process did not start its child'
            time.sleep(0.05)
    child = int((tmp_path / 'parent.log').read_text())
    assert child in descendants(parent.pid)
    kill_tree(parent)
    assert parent.returncode == -signal.SIGKILL
    deadline = time.monotonic() + 10
    while _alive(child):
        assert time.monotonic() < deadline, f'the child {child} outlived its killed parent'
        time.sleep(0.05)


def _alive(pid):
    """Return whether process ``pid`` runs (a zombie does not count)."""
    try:
        state = pathlib.Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()[0]
    except OSError:
        return False
    return state != 'Z'
