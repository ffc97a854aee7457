"""
SIGINT or SIGTERM at any moment ends every node of ours with exit status 0 and no traceback.

The promise holds from the moment the executable's own code runs.  The
moments are counted from when SIGTERM is caught (``SigCgt`` in
``/proc/PID/status``), and for every fourth node from when it starts to load
rclpy (``_rclpy_pybind11`` in ``/proc/PID/maps``), which our entry point
does after installing the handlers: those are signalled while importing.
Before our code, the interpreter itself starts (about 0.1 s; Python's
defaults hold: a traceback for SIGINT, death for SIGTERM), which no Python
program can change.

Whole systems run as a launch file starts them (the recipe of
:func:`dynsim_ros.loop.online.launching.launch_nodes`: clock none, paced and
lockstep, our controller or the setpoint node of an external one), plus
``record``, ``plant_host``, ``lti_plant`` and ``fmu_plant``, each system in
a ROS domain of its own, several at once.  Every process gets its own
signal at its own moment, spread from just after ``exec`` (importing,
``rclpy.init``, discovering) to well into the run (inside timers,
subscription callbacks, ``take_message``, the lockstep bookkeeping), SIGINT
or SIGTERM, some followed by the other one shortly after (as launch
escalates), one batch with a core kept busy.  Each must exit 0 with no
``Traceback`` and no C++ abort in its output.  ``loop`` is signalled too:
its documented status for an interrupted run is 130, without a traceback.
"""

import os
import signal
import subprocess
import sys
import tempfile
import time

from conftest import installed, share, spare_domains
from dynsim_ros.loop.online.launching import launch_nodes
import pytest
import yaml

#: Moments after exec to signal at [s]: spread from the first imports to the running loop.
DELAYS = (0.0, 0.03, 0.08, 0.15, 0.25, 0.35, 0.5, 0.65, 0.8, 1.0, 1.2, 1.4, 1.7, 2.0,
          2.4, 2.8, 3.2, 3.6, 4.0, 4.5)

#: Moments after the start of rclpy's import [s], for a quarter of the nodes: importing.
IMPORT_DELAYS = (0.0, 0.02, 0.05, 0.1, 0.2)

#: Systems: (scenario, clock, controller, real_time_factor); 'hosts' is plant_host and
#: the plants that no scenario uses.
SYSTEMS = (
    ('aircraft_pitch', 'paced', 'builtin', '2.0'),
    ('aircraft_pitch', 'lockstep', 'builtin', '1.0'),
    ('tank', 'none', 'builtin', '1.0'),
    ('hosts', None, None, None),
    ('two_tank', 'paced', 'external', '1.0'),
    ('table', 'lockstep', 'builtin', '1.0'),
    ('aircraft_pitch', 'lockstep', 'external', '1.0'),
    ('tank', 'lockstep', 'builtin', '1.0'),
    ('loop', None, None, None),
    ('aircraft_pitch', 'paced', 'builtin', '2.0'),
    ('tank', 'none', 'builtin', '1.0'),
    ('aircraft_pitch', 'lockstep', 'builtin', '1.0'),
    ('hosts', None, None, None),
    ('loop', None, None, None),
)

#: How many systems run at once, and which batch has a core kept busy.
BATCH, BUSY_BATCH = 5, 1

#: Longest wait for a signalled process to exit [s] (a loaded machine).
EXIT_TIMEOUT = 60.0

#: The exit status of an interrupted ``loop`` (documented in doc/loop.md).
LOOP_INTERRUPTED = 130


def _params_file(directory, values):
    """Write a parameters file giving ``values`` to every node; return its path."""
    fd, path = tempfile.mkstemp(suffix='.yaml', dir=directory)
    with os.fdopen(fd, 'w') as out:
        yaml.safe_dump({'/**': {'ros__parameters': values}}, out)
    return path


def _argv(node, directory):
    """Return the command line of one launch_ros ``Node`` keyword set."""
    argv = [installed(node['executable']), '--ros-args', '-r', f"__node:={node['name']}",
            '-r', f"__ns:={node['namespace']}"]
    for params in node['parameters']:
        path = params if isinstance(params, (str, os.PathLike)) else _params_file(
            directory, params)
        argv += ['--params-file', str(path)]
    for source, target in node['remappings']:
        argv += ['-r', f'{source}:={target}']
    return argv


def _commands(system, directory, fmus, index):
    """Return ``[(label, argv, expected status)]`` of one system."""
    name, clock, controller, rate = system
    if name == 'hosts':
        lti = share('config', 'lti_first_order.yaml')
        return [('plant_host', [installed('plant_host'), 'tank:/h1', 'lti:/h2', '--ros-args',
                                '--params-file', lti], 0),
                ('lti_plant', [installed('lti_plant'), '--ros-args', '--params-file', lti], 0),
                ('fmu_plant', [installed('fmu_plant'), '--ros-args', '-p',
                               f"fmu_path:={fmus['tank_cs']}"], 0),
                ('signal', [installed('signal'), '--ros-args', '-p', 'sample_time:=0.01'], 0)]
    if name == 'loop':
        return [('loop', [installed('loop'), 'tank', '--duration', '3'], LOOP_INTERRUPTED)]
    commands = [(f"{name}/{node['name']}", _argv(node, directory), 0) for node in launch_nodes(
        name, clock=clock, controller=controller, real_time_factor=rate)]
    if name == 'tank' and clock == 'none':
        bag = os.path.join(directory, f'bag{index}')
        commands.append(('record', [installed('record'), '-o', bag,
                                    '--namespace', '/tank', 'level', 'command'], 0))
    return commands


class _Run:
    """One process, the signal it gets and when."""

    def __init__(self, label, argv, expected, env, delay, signals, log, importing=False):
        self.label, self.expected, self.delay, self.signals = label, expected, delay, signals
        self.log, self.importing = log, importing
        with open(log, 'wb') as out:
            # A session of its own: what is left of it (loop's nodes) can be killed at the end.
            self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out,
                                         stderr=subprocess.STDOUT, env=env,
                                         start_new_session=True)
        self.start = None
        self.sent = 0

    def _handling(self):
        """Return whether the process catches SIGTERM (its own code has started)."""
        try:
            with open(f'/proc/{self.proc.pid}/status') as status:
                for line in status:
                    if line.startswith('SigCgt:'):
                        return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
        except OSError:
            pass
        return self.proc.poll() is not None

    def _importing(self):
        """Return whether the process is loading rclpy (our entry point has run)."""
        try:
            with open(f'/proc/{self.proc.pid}/maps', 'rb') as maps:
                return b'_rclpy_pybind11' in maps.read()
        except OSError:
            return self.proc.poll() is not None

    def due(self, now):
        """Send the signals that are due; return whether any is still to come."""
        if self.start is None:
            if not (self._importing() if self.importing else self._handling()):
                return True
            self.start = now
        while self.sent < len(self.signals):
            sig, after = self.signals[self.sent]
            if now < self.start + self.delay + after:
                return True
            if self.proc.poll() is None:
                self.proc.send_signal(sig)
            self.sent += 1
        return False

    def verdict(self):
        """Return None if the process stopped as promised, else what went wrong."""
        try:
            status = self.proc.wait(EXIT_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            status = 'hung (killed)'
        with open(self.log, errors='replace') as log:
            text = log.read()
        names = '+'.join(signal.Signals(s).name for s, _ in self.signals)
        anchor = 'rclpy loading' if self.importing else 'the handlers'
        where = f'{self.label} ({names} {self.delay:.2f} s after {anchor}): '
        if status != self.expected:
            return f'{where}exit {status}, expected {self.expected}\n{text[-1500:]}'
        for bad in ('Traceback', 'terminate called', 'Aborted'):
            if bad in text:
                return f'{where}{bad!r} in the output\n{text[-1500:]}'
        return None


def _signals(index):
    """Return the signals of the ``index``-th process: kind, and a second one sometimes."""
    first = signal.SIGINT if index % 2 == 0 else signal.SIGTERM
    if index % 3 == 2:
        other = signal.SIGTERM if first == signal.SIGINT else signal.SIGINT
        return [(first, 0.0), (other, 0.02 + 0.03 * (index % 5))]
    return [(first, 0.0)]


def _batch(systems, first, directory, fmus, busy):
    """Run ``systems`` at once; return ``(runs, problems)``."""
    domains = spare_domains(len(systems))
    hog = None
    if busy:
        hog = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    runs, index = [], first
    try:
        for system, (domain, _) in zip(systems, domains):
            env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
                       ROS_LOG_DIR=directory)
            for label, argv, expected in _commands(system, directory, fmus, index):
                delay = DELAYS[(index * 7) % len(DELAYS)]
                importing = label != 'loop' and index % 8 in (1, 6)  # SIGTERM, SIGINT
                if importing:
                    delay = IMPORT_DELAYS[index % len(IMPORT_DELAYS)]
                if label == 'loop':
                    delay = 1.5 + index % 4
                runs.append(_Run(label, argv, expected, env, delay, _signals(index),
                                 os.path.join(directory, f'run{index}.log'), importing))
                index += 1
        pending = list(runs)
        while pending:
            now = time.monotonic()
            pending = [run for run in pending if run.due(now)]
            time.sleep(0.005)
        problems = [p for p in (run.verdict() for run in runs) if p is not None]
    finally:
        for run in runs:
            try:
                os.killpg(run.proc.pid, signal.SIGKILL)
            except OSError:
                pass
            run.proc.wait()
        if hog is not None:
            hog.kill()
            hog.wait()
        for _, lock in domains:
            lock.close()
    return runs, problems


@pytest.mark.timeout(240)
def test_signal_at_any_moment_exits_cleanly(tmp_path, fmus):
    """About 50 processes of every kind, signalled at spread-out moments: all exit cleanly."""
    runs, problems = [], []
    for i in range(0, len(SYSTEMS), BATCH):
        done, found = _batch(SYSTEMS[i:i + BATCH], len(runs), str(tmp_path), fmus,
                             busy=i // BATCH == BUSY_BATCH)
        runs += done
        problems += found
    kinds = {run.label.split('/')[-1] for run in runs}
    assert len(runs) >= 50 and {'clock', 'record', 'plant_host', 'loop'} <= kinds
    assert not problems, f'{len(problems)} of {len(runs)} runs:\n' + '\n'.join(problems)
