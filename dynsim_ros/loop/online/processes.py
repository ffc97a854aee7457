"""The node executables of a scenario as child processes: command lines, start, stop."""

import os
import pathlib
import shlex
import shutil
import signal
import subprocess
import time

from dynsim_ros.nodes.stop import STACK_SIGNAL

#: Longest wait for a node to exit after SIGINT [s].
STOP_TIMEOUT = 10.0

#: How long a node that did not exit gets to print its stacks before the kill [s].
STACK_WAIT = 1.0

#: The Fast DDS profile of lockstep runs, in the package's share directory: reliable
#: readers answer a heartbeat, writers an acknack, at once (Fast DDS waits 5 ms each).
LOCKSTEP_PROFILE = 'config/lockstep_fastdds.xml'

#: The environment variables that name Fast DDS's default XML profiles file (2.x, 3.x).
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


class OnlineError(RuntimeError):
    """The online run could not be done (a node failed, no step); the message says why."""


def executable(name):
    """
    Return the path of an installed console script of the package.

    Raises
    ------
    OnlineError
        When the package or the script is not installed.

    """
    try:
        from ament_index_python.packages import get_package_prefix
        prefix = get_package_prefix('dynsim_ros')
    except (ImportError, LookupError, ValueError) as err:
        raise OnlineError(f'dynsim_ros is not installed in the ament index ({err}); build it '
                          'with scripts/setup.sh and source scripts/env.sh') from None
    path = pathlib.Path(prefix) / 'lib' / 'dynsim_ros' / name
    if not path.exists():
        raise OnlineError(f'{path} is missing: rebuild with scripts/setup.sh')
    return str(path)


def command_argv(command, option='--controller-command'):
    """
    Return the argv of a user's command line, checking that its program can be started.

    ``command`` is split as a shell would (no shell runs).  The program is
    the first word: a path (it has a ``/``) must be an executable file, a
    bare name must be found on ``PATH``.

    Raises
    ------
    ValueError
        For a command that is empty or cannot be split, or whose program is
        not found or not executable; the message names ``option`` and the program.

    """
    try:
        argv = shlex.split(command)
    except ValueError as err:
        raise ValueError(f'{option} {command!r} cannot be split: {err}') from None
    if not argv:
        raise ValueError(f'{option} is empty: give the command that starts the controller '
                         'node')
    program = argv[0]
    if os.sep in program:
        path = pathlib.Path(program)
        if not path.is_file():
            raise ValueError(f"{option}: the program '{program}' does not exist (or is not a "
                             'file)')
        if not os.access(path, os.X_OK):
            raise ValueError(f"{option}: the program '{program}' is not executable: chmod +x "
                             f'it, or start it through its interpreter (e.g. python3 '
                             f'{shlex.quote(program)})')
    elif shutil.which(program) is None:
        raise ValueError(f"{option}: the program '{program}' is not found on PATH (give its "
                         'path, or an executable file)')
    return argv


def lockstep_environment(environ=None):
    """
    Return the environment variables that give a process the lockstep Fast DDS profile.

    Empty when ``environ`` (default: ``os.environ``) already names a profiles
    file (the user's own choice stays) or the package is not installed.
    """
    environ = os.environ if environ is None else environ
    if any(environ.get(name) for name in PROFILE_VARIABLES):
        return {}
    try:
        from ament_index_python.packages import get_package_share_directory
        path = pathlib.Path(get_package_share_directory('dynsim_ros')) / LOCKSTEP_PROFILE
    except (ImportError, LookupError, ValueError):
        return {}
    return {name: str(path) for name in PROFILE_VARIABLES} if path.exists() else {}


def command_line(scenario, launch):
    """Return the argv that starts one node of the scenario."""
    argv = [executable(launch.executable), '--ros-args', '-r', f'__ns:={scenario.namespace}']
    for path in scenario.files:
        argv += ['--params-file', str(path)]
    for source, target in launch.remaps:
        argv += ['-r', f'{source}:={target}']
    return argv


#: The executable that runs several of our nodes in one process (lockstep).
HOST = 'loop_host'


def hosted_command_line(scenario, launches):
    """Return the argv that starts the nodes of ``launches`` in one ``loop_host`` process."""
    argv = [executable(HOST)] + [launch.executable for launch in launches]
    argv += ['--ros-args', '-r', f'__ns:={scenario.namespace}']
    for path in scenario.files:
        argv += ['--params-file', str(path)]
    for launch in launches:
        for source, target in launch.remaps:
            argv += ['-r', f'{launch.name}:{source}:={target}']
    return argv


class NodeProcess:
    """
    One node executable run as a child process, its output in a log file.

    Parameters
    ----------
    launch : dynsim_ros.loop.scenario.NodeLaunch
        What to start.
    argv : list of str
        Its command line.
    logdir : pathlib.Path
        Where its log (stdout and stderr) goes.
    log_name : str, optional
        The log file's name without ``.log`` (default: the node name).
    env : dict, optional
        Extra environment variables of the process.

    """

    def __init__(self, launch, argv, logdir, log_name=None, env=None):
        self.launch = launch
        self.argv = argv
        self.log_path = pathlib.Path(logdir) / f'{log_name or launch.name}.log'
        env = dict(os.environ, PYTHONUNBUFFERED='1', **(env or {}))
        with open(self.log_path, 'wb') as log:
            self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log,
                                         stderr=subprocess.STDOUT, env=env)
        self.exit_code = None
        self.interrupted = False

    def sharing(self, launch):
        """Return a view of this process as the process of another node it hosts."""
        view = object.__new__(NodeProcess)
        view.__dict__.update(self.__dict__, launch=launch)
        return view

    @property
    def name(self):
        """Return the node name."""
        return self.launch.name

    def exited(self):
        """Return the exit status if the process has ended, else None."""
        return self.proc.poll()

    def output_tail(self, lines=20):
        """Return the last ``lines`` lines of the process's output."""
        try:
            text = self.log_path.read_text(errors='replace')
        except OSError:
            return '(no output)'
        return '\n'.join(text.splitlines()[-lines:]) or '(no output)'

    def error_line(self):
        """Return the most telling line of the node's output (an ``error:`` line if any)."""
        try:
            lines = [ln.strip() for ln in self.log_path.read_text(errors='replace').splitlines()
                     if ln.strip()]
        except OSError:
            return '(no output)'
        for line in reversed(lines):
            if 'error' in line.lower():
                return line
        return lines[-1] if lines else '(no output)'

    def interrupt(self):
        """Send SIGINT once, if the process still runs (a stop request; see :meth:`stop`)."""
        if self.proc.poll() is None and not self.interrupted:
            self.proc.send_signal(signal.SIGINT)
            self.interrupted = True

    def stop(self, timeout=STOP_TIMEOUT):
        """Send SIGINT, wait for the exit and return the status (None when killed)."""
        self.interrupt()
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            # Where it is stuck, into its log (our executables print their stacks on it).
            self.proc.send_signal(STACK_SIGNAL)
            try:
                self.proc.wait(STACK_WAIT)
            except subprocess.TimeoutExpired:
                pass
            kill_tree(self.proc)
            self.exit_code = None
            return None
        self.exit_code = self.proc.returncode
        return self.exit_code


def stop_all(processes, timeout=STOP_TIMEOUT):
    """
    Stop node processes together; return their exit statuses by node name.

    Every process gets SIGINT at once (last started first), then all share
    one ``timeout`` [s]: one slow exit does not add to the others', and a
    process still running at the end is killed (status None).
    """
    interrupted = set()
    for proc in reversed(processes):
        if id(proc.proc) not in interrupted:    # nodes sharing a process: one signal
            proc.interrupt()
            interrupted.add(id(proc.proc))
    deadline = time.monotonic() + timeout
    return {proc.name: proc.stop(max(0.0, deadline - time.monotonic()))
            for proc in reversed(processes)}


def descendants(pid):
    """Return the pids of every process below ``pid`` (children first; from /proc)."""
    children = {}
    for entry in pathlib.Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            # The parent pid is the 2nd field after the ")" that ends the command name.
            parent = int((entry / 'stat').read_text().rpartition(')')[2].split()[1])
        except (OSError, ValueError, IndexError):
            continue                # gone meanwhile, or not readable
        children.setdefault(parent, []).append(int(entry.name))
    found, todo = [], [pid]
    while todo:
        below = children.get(todo.pop(), [])
        found += below
        todo += below
    return found


def kill_tree(proc):
    """
    SIGKILL a ``subprocess.Popen`` and every process below it, and reap it.

    The processes below are found first: once the parent is gone they
    belong to init and nothing would stop them (a ``ros2 launch`` or a
    ``loop`` killed leaves its nodes running otherwise).
    """
    below = descendants(proc.pid) if proc.poll() is None else []
    for pid in [proc.pid] + below:
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    proc.wait()
