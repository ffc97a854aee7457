"""
One ``loop`` run as a child process, its ``--json`` and ``--csv`` read back.

:func:`run_loop` runs one scenario exactly as the ``loop`` command does (the
installed ``loop`` executable, so every node is a process of its own) and
returns a :class:`LoopResult`.  Users reach it as
:func:`dynsim_ros.testing.run_loop`; robustness campaigns run their lockstep
runs with it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import json
import os
import pathlib
import random
import shlex
import signal
import subprocess
import tempfile
from typing import Any, TYPE_CHECKING, TypeAlias

from dynsim_ros.loop.online.processes import executable, kill_tree, OnlineError
from dynsim_ros.loop.output.results import read_csv
from dynsim_ros.loop.scenario import load
from dynsim_ros.loop.scenario.clocked import CLOCKS, CONTROLLERS
import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # imported for the annotations only
    from dynsim_ros.loop.scenario import Scenario

#: A path given as a string or a path-like object.
StrPath: TypeAlias = str | os.PathLike[str]
#: A ``controller_command``: a command line, or a sequence of arguments (or paths).
Command: TypeAlias = str | Sequence[StrPath]

#: Wall seconds allowed for starting and stopping the nodes, beyond the run itself.
START_STOP_SLACK = 120.0


class LoopError(RuntimeError):
    """``loop`` could not run the scenario (bad arguments, a crash, a timeout); says why."""


@dataclass
class LoopResult:
    """
    The judged result of one loop run.

    Attributes
    ----------
    scenario : str
        The scenario's name (its namespace).
    metrics : dict
        ``rise_time``, ``overshoot``, ``settling_time``, ``steady_state_error``,
        ``peak_command`` and the other step metrics; for a disturbance
        scenario ``peak``, ``passive_peak``, ``peak_reduction``.  None for a
        metric that could not be measured.
    requirements : dict
        Requirement name (``overshoot_max``, ``command_range``, ...) -> passed.
    passed : bool
        Every requirement met.
    healthy : bool
        No real-time problem (see ``doc/loop.md``).
    problems : list of str
        Why the run is not healthy, one line each.
    trace : dict of str to numpy.ndarray
        The judged signals, one sample per plant frame: ``t``, ``setpoint``,
        ``measurement``, ``command``, ``output`` and, with a disturbance,
        ``disturbance`` (``doc/scenario.md``).
    status : int
        ``loop``'s exit status.
    record : dict
        The whole ``--json`` record of the run.
    output : str
        ``loop``'s standard output and error (the report).
    directory : pathlib.Path or None
        Where the JSON and CSV files were written, when kept.

    """

    scenario: str
    metrics: dict[str, Any]
    requirements: dict[str, bool]
    passed: bool
    healthy: bool
    problems: list[str]
    trace: dict[str, NDArray[np.float64]]
    status: int
    record: dict[str, Any] = field(default_factory=dict)
    output: str = ''
    directory: pathlib.Path | None = None

    def summary(self) -> str:
        """Return the requirements, metrics and problems in a few lines, for messages."""
        lines = [f'{self.scenario}: passed={self.passed} healthy={self.healthy}']
        lines += [f"  {'PASS' if ok else 'FAIL'} {name}"
                  for name, ok in self.requirements.items()]
        lines += [f'  {name} = {value}' for name, value in self.metrics.items()]
        lines += [f'  problem: {p}' for p in self.problems]
        return '\n'.join(lines)


def _loop_executable() -> str:
    """Return the installed ``loop`` console script."""
    try:
        return executable('loop')
    except OnlineError as err:
        raise LoopError(str(err)) from None


def command_text(controller_command: Command) -> str:
    """
    Return a :func:`run_loop` ``controller_command`` as ``loop --controller-command`` text.

    A string is passed on as it is (``loop`` splits it with shell rules); a
    sequence of arguments is joined with shell quoting (:func:`shlex.join`),
    so that ``loop``'s split gives exactly these arguments back, spaces and
    quotes included.

    Raises
    ------
    TypeError
        For anything but a string or a sequence of strings (or path-like objects).
    ValueError
        For an empty command.

    """
    if isinstance(controller_command, str):
        text = controller_command
    elif isinstance(controller_command, Sequence) and not isinstance(
            controller_command, (bytes, bytearray)):
        args = []
        for arg in controller_command:
            if not isinstance(arg, (str, os.PathLike)) or not isinstance(os.fspath(arg), str):
                raise TypeError(f'controller_command: every argument must be a str (or a '
                                f'path), not {type(arg).__name__} {arg!r}')
            args.append(os.fspath(arg))
        text = shlex.join(args)
    else:
        raise TypeError(f'controller_command must be a str (a command line, split with shell '
                        f'rules) or a sequence of arguments, not '
                        f'{type(controller_command).__name__} {controller_command!r}')
    if not text.strip():
        raise ValueError('controller_command is empty: give the command that starts the '
                         'controller node')
    return text


def loop_argv(scenario: str, *, clock: str = 'lockstep', controller: str = 'builtin',
              controller_command: Command | None = None, params_files: Sequence[StrPath] = (),
              duration: float | None = None, real_time_factor: float = 1.0) -> list[str]:
    """
    Return the ``loop`` arguments (after the executable) of a :func:`run_loop` call.

    Raises
    ------
    TypeError
        For a ``controller_command`` that is neither a string nor a sequence.
    ValueError
        For a clock, controller or real-time factor that is not allowed, or
        an empty ``controller_command``.

    """
    if clock not in CLOCKS:
        raise ValueError(f"clock {clock!r} is not allowed: one of {', '.join(CLOCKS)}")
    if controller not in CONTROLLERS:
        raise ValueError(f'controller {controller!r} is not allowed: one of '
                         f"{', '.join(CONTROLLERS)}")
    if not (isinstance(real_time_factor, (int, float)) and real_time_factor > 0):
        raise ValueError(f'real_time_factor {real_time_factor!r} is not allowed: a number > 0')
    argv = [str(scenario)]
    if duration is not None:
        argv += ['--duration', repr(float(duration))]
    for path in params_files:
        argv += ['--params-file', str(path)]
    if clock != 'wall':
        argv += ['--clock', clock]
        if clock == 'paced':
            argv += ['--real-time-factor', repr(float(real_time_factor))]
    command = None if controller_command is None else command_text(controller_command)
    if controller == 'external' or command is not None:
        argv += ['--controller', 'external']
    if command is not None:
        argv += ['--controller-command', command]
    return argv


def _domain_id(domain_id: int | None) -> str:
    """Return the ROS domain of a run: the argument, the environment's, or a random one."""
    if domain_id is not None:
        return str(int(domain_id))
    return os.environ.get('ROS_DOMAIN_ID') or str(random.randint(1, 100))


def _timeout(scenario: Scenario, clock: str, real_time_factor: float) -> float:
    """Return the wall seconds a run may take before it is stopped."""
    simulated = scenario.step.time + scenario.duration
    rate = real_time_factor if clock == 'paced' else 1.0
    return START_STOP_SLACK + 3.0 * simulated / rate


def run_loop(scenario: str, *, clock: str = 'lockstep', controller: str = 'builtin',
             controller_command: Command | None = None, params_files: Sequence[StrPath] = (),
             duration: float | None = None, real_time_factor: float = 1.0,
             domain_id: int | None = None, directory: StrPath | None = None,
             timeout: float | None = None) -> LoopResult:
    """
    Run a scenario as ``loop`` does and return its :class:`LoopResult`.

    Parameters
    ----------
    scenario : str
        A shipped scenario's name or the path of a scenario file.
    clock : str
        ``wall`` (the system clock), ``paced`` or ``lockstep`` (the clock node).
    controller : str
        ``builtin`` (the scenario's controller node) or ``external``: the
        runner waits for a node that subscribes ``measurement`` and
        ``setpoint`` and publishes ``command`` in the scenario's namespace.
    controller_command : str or sequence of str, optional
        What starts the user's controller (implies ``external``): a command
        line, split with shell rules (``'python3 "my pid.py" -v'``), or a
        sequence of arguments used as they are, as :mod:`subprocess` takes
        them (``[sys.executable, 'my pid.py', '-v']``).  The runner starts
        it in the scenario's namespace, domain and clock; a program that
        cannot be started (not found, not executable) is a ``LoopError``
        with ``loop``'s one error line, before any node starts.
    params_files : sequence of str or os.PathLike
        Extra ROS 2 parameters files (``loop --params-file``).
    duration : float, optional
        Seconds judged after the step (default: the scenario's).
    real_time_factor : float
        Rate of the paced clock.
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` of the run (default: the environment's, else random).
    directory : str or os.PathLike, optional
        Where ``result.json``, ``trace.csv`` and ``loop.log`` are written and
        kept (default: a temporary directory, removed afterwards).
    timeout : float, optional
        Wall seconds before the run is stopped (default: generous, from the
        scenario's step time and duration).

    Raises
    ------
    dynsim_ros.loop.scenario.ScenarioError
        For a scenario (or params file) that cannot be used; nothing is started.
    TypeError
        For a ``controller_command`` that is neither a string nor a sequence
        of strings; nothing is started.
    ValueError
        For a clock, controller or real-time factor that is not allowed, or
        an empty ``controller_command``.
    LoopError
        When ``loop`` refuses the arguments, crashes or times out.

    """
    argv = loop_argv(scenario, clock=clock, controller=controller,
                     controller_command=controller_command, params_files=params_files,
                     duration=duration, real_time_factor=real_time_factor)
    loaded = load(scenario, params_files, duration)
    if timeout is None:
        timeout = _timeout(loaded, clock, real_time_factor)
    if directory is None:
        with tempfile.TemporaryDirectory(prefix='dynsim_loop_') as tmp:
            return _run(argv, pathlib.Path(tmp), domain_id, timeout, keep=False)
    directory = pathlib.Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return _run(argv, directory, domain_id, timeout, keep=True)


def _run(argv: list[str], directory: pathlib.Path, domain_id: int | None, timeout: float,
         keep: bool) -> LoopResult:
    """Run ``loop`` with the outputs in ``directory``; return the result."""
    json_path, csv_path = directory / 'result.json', directory / 'trace.csv'
    log_path = directory / 'loop.log'
    for path in (json_path, csv_path):
        path.unlink(missing_ok=True)
    command = [_loop_executable()] + argv + ['--json', str(json_path), '--csv', str(csv_path)]
    env = dict(os.environ, ROS_DOMAIN_ID=_domain_id(domain_id), PYTHONUNBUFFERED='1')
    with open(log_path, 'wb') as log:
        proc = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=env)
        try:
            status = proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(30.0)
            except subprocess.TimeoutExpired:
                kill_tree(proc)             # loop and the nodes it started
            raise LoopError(f'loop {" ".join(argv)} did not finish within {timeout:g} s; '
                            f'its output:\n{_tail(log_path)}') from None
    output = log_path.read_text(errors='replace')
    if not json_path.is_file():
        raise LoopError(f'loop {" ".join(argv)} exited with status {status} without a '
                        f'result; its output:\n{_tail(log_path)}')
    (record,) = json.loads(json_path.read_text())['runs']
    if record.get('error') and record.get('status') == 2:
        raise LoopError(f"loop {' '.join(argv)}: {record['error']}")
    trace = read_csv(csv_path) if csv_path.is_file() else {}
    return LoopResult(
        scenario=record['scenario'], metrics=dict(record['metrics']),
        requirements=dict(record['requirements']), passed=bool(record['passed']),
        healthy=bool(record['healthy']), problems=list(record['problems']), trace=trace,
        status=status, record=record, output=output, directory=directory if keep else None)


def _tail(path: pathlib.Path, lines: int = 40) -> str:
    """Return the last lines of a log file."""
    try:
        return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])
    except OSError:
        return '(no output)'
