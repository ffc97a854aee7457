"""
Optional libraries (mcap, matplotlib, fmpy): a command runs without them until it needs one.

Each library is hidden by a directory put first on ``PYTHONPATH`` whose
``NAME/__init__.py`` raises ImportError, as on a workspace set up with
rosdep alone (mcap and fmpy have no rosdep key).  Without them ``loop``
runs, online and offline, and so do the plants it starts; a feature that
needs one refuses with one ``PROG: error:`` line naming the library and how
to install it, exit status 2, before anything runs.
"""

import os
import subprocess

from conftest import error_line, installed
from dynsim_ros.optional import OPTIONAL
import pytest


@pytest.fixture
def hidden(tmp_path):
    """Return an environment in which every optional library fails to import."""
    folder = tmp_path / 'hidden'
    for name in OPTIONAL:
        (folder / name).mkdir(parents=True)
        (folder / name / '__init__.py').write_text(
            f"raise ImportError('{name} is hidden by the test')\n")
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(folder), env.get('PYTHONPATH')) if p)
    return env


def run(env, prog, *args, timeout=120):
    """Run an installed command in ``env``; return the completed process."""
    return subprocess.run([installed(prog), *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


def test_the_libraries_are_hidden(hidden):
    """The hiding works: importing any of them fails in that environment."""
    for name in OPTIONAL:
        proc = subprocess.run(['python3', '-c', f'import {name}'], env=hidden,
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 1 and 'hidden by the test' in proc.stderr, name


@pytest.mark.ros
def test_loop_runs_without_any_optional_library(hidden, tmp_path):
    """Online in lockstep (the plant, sensor, controller, clock and runner) and offline."""
    online = run(hidden, 'loop', 'tank', '--clock', 'lockstep', '--duration', '2',
                 '--json', str(tmp_path / 'run.json'))
    assert online.returncode == 0, online.stdout[-2000:] + online.stderr
    assert 'Traceback' not in online.stderr and 'run HEALTHY' in online.stdout
    offline = run(hidden, 'loop', 'tank', '--offline', '--duration', '2')
    assert offline.returncode == 0 and 'PASS' in offline.stdout, offline.stderr
    simulate = run(hidden, 'simulate', 'tank', '--duration', '0.1')
    assert simulate.returncode == 0 and simulate.stdout.startswith('t,'), simulate.stderr


def _refusals(tmp_path):
    """Return ``(prog, args, library, path that must not be made)`` of each feature."""
    bag = tmp_path / 'bag'
    plot = tmp_path / 'plot.png'
    fmu = tmp_path / 'model.fmu'
    fmu.write_bytes(b'')
    return [
        ('loop', ['tank', '--record', str(bag)], 'mcap', bag),
        ('loop', ['tank', '--offline', '--plot', str(plot)], 'matplotlib', plot),
        ('simulate', ['tank', '--duration', '0.1', '--plot', str(plot)], 'matplotlib', plot),
        ('record', ['-o', str(bag)], 'mcap', bag),
        ('report', [str(bag)], 'mcap', None),
        ('fmu_plant', ['--ros-args', '-p', f'fmu_path:={fmu}'], 'fmpy', None),
    ]


@pytest.mark.ros
def test_a_feature_without_its_library_is_one_error_line(hidden, tmp_path):
    """--record, record, report: mcap; --plot: matplotlib; fmu_plant: fmpy. Exit 2, no files."""
    cases = _refusals(tmp_path)
    procs = [subprocess.Popen([installed(prog), *args], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=hidden)
             for prog, args, _, _ in cases]
    for (prog, args, library, made), proc in zip(cases, procs):
        out, err = proc.communicate(timeout=120)
        line = error_line(subprocess.CompletedProcess(args, proc.returncode, out, err), prog)
        key, pip = OPTIONAL[library]
        assert f"the Python package '{library}'" in line and pip in line, line
        assert (f'apt install {key}' in line) if key else 'no rosdep key' in line, line
        assert made is None or not made.exists(), (prog, args)


@pytest.mark.ros
def test_with_the_libraries_the_same_commands_get_past_the_check(tmp_path):
    """The refusal is about the library only: with it, each command goes on to its work."""
    plot = tmp_path / 'plot.png'
    proc = run(dict(os.environ), 'simulate', 'tank', '--duration', '0.1', '--plot', str(plot))
    assert proc.returncode == 0 and plot.stat().st_size > 0, proc.stderr
    proc = run(dict(os.environ), 'report', str(tmp_path / 'no_bag'))
    assert proc.returncode == 2 and 'no_bag' in proc.stderr, proc.stderr
    fmu = tmp_path / 'model.fmu'
    fmu.write_bytes(b'')
    proc = run(dict(os.environ), 'fmu_plant', '--ros-args', '-p', f'fmu_path:={fmu}')
    assert proc.returncode == 2 and 'ZIP' in proc.stderr, proc.stderr
