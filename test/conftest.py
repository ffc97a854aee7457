"""Shared test fixtures: an isolated ROS domain and the installed executables."""

import contextlib
import importlib.util
import os
import pathlib
import shutil
import signal
import subprocess
import time

from dynsim_ros.loop.online import domains
from dynsim_ros.loop.online.processes import descendants, kill_tree
from dynsim_ros.nodes.stop import STACK_SIGNAL
import pytest


def _allocate():
    """
    Return ``(domain, lock)``: a ROS domain no other test run on this machine uses.

    ``DYNSIM_TEST_DOMAIN_ID`` pins the domain (refused when another run holds
    it); otherwise the first free one of :data:`dynsim_ros.loop.online.domains.DOMAINS`.
    The ambient ``ROS_DOMAIN_ID`` is ignored on purpose: tests must not join the
    domain of a system someone is running.
    """
    pinned = os.environ.get('DYNSIM_TEST_DOMAIN_ID')
    try:
        return domains.allocate(pinned)
    except domains.NoFreeDomain as err:
        hint = '; unset DYNSIM_TEST_DOMAIN_ID to get a free domain' if pinned else ''
        raise pytest.UsageError(f'{err}{hint}') from None


def spare_domains(count):
    """
    Return ``count`` more free domains for this run: a list of ``(domain, lock)``.

    For tests that run several ROS systems at once, each in a domain of its
    own; close each lock (``lock.close()``) when done with the domain.
    """
    taken = []
    for domain in domains.DOMAINS:
        lock = domains.take(domain)
        if lock is not None:
            taken.append((domain, lock))
            if len(taken) == count:
                return taken
    for _, lock in taken:
        lock.close()
    pytest.fail(f'fewer than {count} free ROS domains in '
                f'{domains.DOMAINS.start}..{domains.DOMAINS.stop - 1}')


# Every test run (and the nodes it starts) talks in a domain of its own,
# held until the process ends, and discovers only on this machine.
DOMAIN, _DOMAIN_LOCK = _allocate()
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)


def pytest_report_header(config):
    """Name the domain of this run."""
    return f'ROS_DOMAIN_ID={DOMAIN} (lock {domains.LOCK.format(DOMAIN)})'


REPO = pathlib.Path(__file__).resolve().parent.parent


def _install_prefix():
    """
    Return the install prefix of dynsim_ros.

    The ament index knows it once an install space is sourced (this repo's
    ``install/`` via scripts/env.sh, or a colcon workspace's); otherwise this
    repo's own ``install/dynsim_ros``.
    """
    try:
        from ament_index_python.packages import get_package_prefix
        return pathlib.Path(get_package_prefix('dynsim_ros'))
    except (ImportError, LookupError, ValueError):
        return REPO / 'install' / 'dynsim_ros'


INSTALL = _install_prefix()


def installed(name):
    """Return the path of an installed console script, failing loudly if absent."""
    path = INSTALL / 'lib' / 'dynsim_ros' / name
    if not path.exists():
        pytest.fail(f'{path} is missing: run scripts/setup.sh (or colcon build and source '
                    'the install space) first')
    return str(path)


def ctrl_c(proc):
    """
    Send SIGINT as a terminal's Ctrl-C does: to the whole process group ``proc`` leads.

    Start ``proc`` with ``start_new_session=True``.  A ``ros2 launch`` signalled alone
    at times does not act on SIGINT while its nodes are silent (its event loop waits in
    ``select``: seen twice with one quiet tank_plant, stacks taken); its nodes getting
    the signal as well, as from a terminal, end that wait.
    """
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGINT)


def kill_with_stacks(proc, wait=1.0):
    """
    Kill a hung ``ros2 launch`` (or ``loop``) and what it started, their stacks in the logs first.

    Our nodes print every thread's stack on ``STACK_SIGNAL``; a Python parent
    started with ``PYTHONFAULTHANDLER=1`` in its environment prints its own on
    SIGABRT.  After ``wait`` s everything is killed (``kill_tree``).
    """
    below = descendants(proc.pid) if proc.poll() is None else []
    for pid in below:
        with contextlib.suppress(OSError):
            os.kill(pid, STACK_SIGNAL)
    if below:
        time.sleep(wait)                # the parent relays their stacks into its log
    if proc.poll() is None:
        with contextlib.suppress(OSError):
            proc.send_signal(signal.SIGABRT)
        time.sleep(wait)
    for pid in below:                   # gone to init once the parent is dead
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    kill_tree(proc)


def run_installed(name, *args, check=True, timeout=120):
    """
    Run an installed console script with ``args``; return the completed process.

    With ``check`` it must exit 0 without a traceback on stderr.
    """
    proc = subprocess.run([installed(name), *args], capture_output=True, text=True,
                          timeout=timeout)
    if check:
        assert proc.returncode == 0, proc.stderr
        assert 'Traceback' not in proc.stderr
    return proc


def error_line(proc, prog):
    """
    Check a refused run of ``prog`` and return its error line.

    Exit status 2, no traceback, nothing on stdout, and one ``PROG: error:``
    line (after a usage line, if any).
    """
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr
    assert proc.stdout == ''
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith(f'{prog}: error: '), proc.stderr
    if not lines[0].startswith('usage:'):
        assert len(lines) == 1, proc.stderr
    return lines[-1]


def share(*parts):
    """Return a path under the installed share/dynsim_ros directory."""
    return str(INSTALL.joinpath('share', 'dynsim_ros', *parts))


#: Frames a real-time test plant catches up before it slips: 3 s at 100 Hz.  Other test
#: runs on the two cores can stall a plant for a second or more, and a slip (a gap in the
#: frames, an unhealthy run) would fail a test that is about something else.
LOADED_CATCH_UP = 300


def catch_up_file(tmp_path, plant_fqn):
    """Write a params file giving the plant node ``plant_fqn`` LOADED_CATCH_UP; return it."""
    path = tmp_path / 'loaded_catch_up.yaml'
    path.write_text(f'{plant_fqn}:\n  ros__parameters:\n'
                    f'    max_catch_up_frames: {LOADED_CATCH_UP}\n')
    return str(path)


@pytest.fixture(scope='module')
def ros_module():
    """Initialise rclpy (its default context) for one test module; shut it down after."""
    import rclpy
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture
def ros():
    """Initialise rclpy (its default context) for one test; shut it down after."""
    import rclpy
    rclpy.init()
    yield
    rclpy.try_shutdown()


@pytest.fixture(scope='session')
def fmus(tmp_path_factory):
    """Return ``{variant: path}`` of the test FMUs, built once per session (test/fmu_build.py)."""
    from fmu_build import build_all
    return build_all(tmp_path_factory.mktemp('fmus'))


#: How to get the real ROS tools (ros2cli, launch, launch_testing, simulation_interfaces).
ROS_TOOLS_INSTALL = ('install the ROS 2 Jazzy tools: DYNSIM_ROS_TOOLS=../shared/ros-tools '
                     'scripts/setup.sh (pip install --find-links ../shared/ros-tools/wheels '
                     '-r ../shared/ros-tools/requirements.txt), or source a ROS 2 Jazzy '
                     'installation (apt: ros-jazzy-ros-base ros-jazzy-launch-testing-ros '
                     'ros-jazzy-simulation-interfaces)')


def missing_ros_tools(names):
    """
    Return the ones of ``names`` that are not here.

    A name with a ``/`` or one of ``ros2``, ``launch_test`` is an executable on
    PATH; any other name is a Python module (``launch_ros``, ``launch_testing``,
    ``simulation_interfaces``, ...).
    """
    missing = []
    for name in names:
        if name in ('ros2', 'launch_test'):
            found = shutil.which(name) is not None
        else:
            try:
                found = importlib.util.find_spec(name) is not None
            except (ImportError, ValueError):
                found = False
        if not found:
            missing.append(name)
    return missing


def require_ros_tools(*names):
    """
    Skip the calling test when a ROS tool of ``names`` is missing; fail instead under CI.

    With ``CI=true`` a missing tool is a failure, so that a CI run without the
    tools cannot pass by skipping what it was meant to check.
    """
    missing = missing_ros_tools(names)
    if not missing:
        return
    reason = f'needs {", ".join(missing)}: {ROS_TOOLS_INSTALL}'
    if os.environ.get('CI', '').lower() == 'true':
        pytest.fail(f'CI=true and a ROS tool is missing: {reason}', pytrace=False)
    pytest.skip(reason)


def pytest_runtest_setup(item):
    """Check ``@pytest.mark.ros_tools(NAME, ...)``: see :func:`require_ros_tools`."""
    for mark in item.iter_markers(name='ros_tools'):
        require_ros_tools(*mark.args)
