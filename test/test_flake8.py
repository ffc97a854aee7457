"""Run ament_flake8 on the package, as the ROS 2 buildfarm would."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent

#: ament_flake8 in a fresh interpreter: flake8 forks worker processes, and a fork of this
#: pytest process, which holds the DDS threads of earlier tests, can hang in the child.
SCRIPT = ('import sys\n'
          'from ament_flake8.main import main_with_errors\n'
          'rc, errors = main_with_errors(argv=sys.argv[1:])\n'
          'print("\\n".join(errors))\n'
          'sys.exit(rc)\n')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """The package, its tests, launch files and examples pass flake8 (99 columns)."""
    proc = subprocess.run(
        [sys.executable, '-c', SCRIPT] + [str(ROOT / p) for p in (
            'dynsim_ros', 'test', 'launch', 'examples', 'setup.py')],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, 'code style errors / warnings:\n' + proc.stdout + proc.stderr
