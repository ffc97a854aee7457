"""Run ament_flake8 on the package, as the ROS 2 buildfarm would."""

import pathlib

from ament_flake8.main import main_with_errors
import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    """The package, its tests, launch files and examples pass flake8 (99 columns)."""
    rc, errors = main_with_errors(argv=[str(ROOT / p) for p in (
        'dynsim_ros', 'test', 'launch', 'examples', 'setup.py')])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
