"""The user's controller command: a string or a list from run_loop, a program loop can start."""

import os
import pathlib
import shlex
import shutil
import subprocess
import sys

from conftest import installed
from dynsim_ros.loop.online.processes import command_argv
from dynsim_ros.testing import command_text, loop_argv, run_loop
import pytest

HERE = pathlib.Path(__file__).resolve().parent

#: Arguments a naive split would break: spaces, both quotes, a backslash, an empty one.
AWKWARD = ['a b', "it's", 'say "hi"', 'back\\slash', '', '$HOME', '*']


def test_a_string_is_passed_on_as_it_is():
    """A command line goes to loop unchanged; loop splits it with shell rules."""
    line = f'{sys.executable} "my pid.py" --name \'a b\''
    assert loop_argv('tank', clock='wall', controller_command=line)[-2:] == \
        ['--controller-command', line]
    assert command_argv(line) == [sys.executable, 'my pid.py', '--name', 'a b']


@pytest.mark.parametrize('make', [list, tuple])
def test_a_sequence_crosses_to_loop_argument_for_argument(make):
    """A list (or tuple) is quoted so that loop's split gives exactly the same arguments."""
    args = make([sys.executable, pathlib.Path('/tmp/my dir/pid.py')] + AWKWARD)
    argv = loop_argv('tank', clock='wall', controller_command=args)
    assert argv[1:3] == ['--controller', 'external'] and argv[3] == '--controller-command'
    expected = [sys.executable, '/tmp/my dir/pid.py'] + AWKWARD
    assert shlex.split(argv[4]) == expected
    assert command_argv(argv[4]) == expected


@pytest.mark.parametrize('value, kind', [
    (42, 'int'), (b'python3 pid.py', 'bytes'), ({'python3'}, 'set'),
    (pathlib.Path('pid.py'), 'PosixPath')])
def test_neither_a_string_nor_a_sequence_is_a_type_error(value, kind):
    """The TypeError names the argument and what was given; nothing is started."""
    with pytest.raises(TypeError, match=f'controller_command must be a str .* not {kind}'):
        run_loop('tank', clock='wall', controller_command=value)


def test_a_sequence_of_other_things_is_a_type_error():
    """Every argument must be a string (or a path)."""
    with pytest.raises(TypeError, match='controller_command: every argument must be a str'):
        command_text([sys.executable, 3])


@pytest.mark.parametrize('value', ['', '  ', [], ()])
def test_an_empty_command_is_refused(value):
    """An empty command is a ValueError, not a silently builtin controller."""
    with pytest.raises(ValueError, match='controller_command is empty'):
        run_loop('tank', clock='wall', controller_command=value)


def loop(*args, timeout=60):
    """Run the installed ``loop``; return the completed process."""
    return subprocess.run([installed('loop'), *args], capture_output=True, text=True,
                          timeout=timeout)


def not_executable(tmp_path):
    """Return the path of a file that exists but may not be executed."""
    path = tmp_path / 'my pid.py'
    shutil.copy(HERE / 'external_pid.py', path)
    path.chmod(0o644)
    return path


@pytest.mark.parametrize('case', ['missing', 'missing path', 'not executable', 'directory'])
def test_a_program_that_cannot_start_is_one_error_line_before_any_node(case, tmp_path):
    """Exit 2, one ``loop: error:`` line naming the program, nothing started."""
    program = {'missing': 'no-such-program-dynsim',
               'missing path': str(tmp_path / 'nowhere' / 'pid.py'),
               'not executable': str(not_executable(tmp_path)),
               'directory': str(tmp_path)}[case]
    proc = loop('aircraft_pitch', '--clock', 'lockstep',
                '--controller-command', f'{shlex.quote(program)} --verbose')
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stdout == ''            # no "starting ..." line: no node was started
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('loop: error: --controller-command: '), lines
    assert f"'{program}'" in lines[0], lines
    if case == 'not executable':
        assert 'is not executable' in lines[0]
    elif case == 'missing':
        assert 'not found on PATH' in lines[0]


def test_run_loop_reports_loops_error_line(tmp_path):
    """Through run_loop the same refusal is a LoopError carrying loop's error line."""
    from dynsim_ros.testing import LoopError
    program = not_executable(tmp_path)
    with pytest.raises(LoopError, match="(?s)status 2 .*the program '.*my pid.py' is not "
                       'executable'):
        run_loop('aircraft_pitch', controller_command=[str(program)], timeout=60)


def copied_pid(tmp_path):
    """Return external_pid.py copied into a directory whose name has a space and a quote."""
    folder = tmp_path / "user's controllers dir"
    folder.mkdir()
    path = folder / 'pid.py'
    shutil.copy(HERE / 'external_pid.py', path)
    return path


@pytest.mark.ros
@pytest.mark.slow
def test_a_list_starts_the_users_controller(tmp_path):
    """A list whose script path holds a space and a quote (a string: test_loop_clock.py)."""
    path = copied_pid(tmp_path)
    result = run_loop('aircraft_pitch', controller_command=[sys.executable, path],
                      duration=1.0)
    assert 'external controller: /aircraft_pitch/user_pid' in result.output, result.output
    assert result.healthy, result.summary()
    assert result.trace['command'].size > 20


def test_a_program_on_path_is_found(tmp_path, monkeypatch):
    """A bare name is looked up on PATH, as a shell does; an executable path is accepted."""
    script = tmp_path / 'my-controller'
    script.write_text('#!/bin/sh\n')
    script.chmod(0o755)
    monkeypatch.setenv('PATH', f'{tmp_path}{os.pathsep}{os.environ["PATH"]}')
    assert command_argv('my-controller -x') == ['my-controller', '-x']
    assert command_argv(f'{script} -x') == [str(script), '-x']
