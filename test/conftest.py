"""Shared test fixtures: an isolated ROS domain and the installed executables."""

import os
import pathlib
import random

import pytest

# Every test process (and the nodes it starts) talks in a domain of its own.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 100)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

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


def share(*parts):
    """Return a path under the installed share/dynsim_ros directory."""
    return str(INSTALL.joinpath('share', 'dynsim_ros', *parts))


@pytest.fixture(scope='session')
def fmus(tmp_path_factory):
    """Return ``{variant: path}`` of the test FMUs, built once per session (test/fmu_build.py)."""
    from fmu_build import build_all
    return build_all(tmp_path_factory.mktemp('fmus'))
