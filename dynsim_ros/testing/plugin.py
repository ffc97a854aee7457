"""
The pytest plugin of dynsim_ros: the ``dynsim_loop`` fixture.

Registered through the ``pytest11`` entry point, so a test file needs no
conftest::

    def test_my_controller(dynsim_loop):
        result = dynsim_loop('aircraft_pitch', controller_command='python3 my_pid.py')
        assert result.passed and result.healthy, result.summary()

Each call runs :func:`dynsim_ros.testing.run_loop` with the test's own
``tmp_path`` as the directory (``result.json``, ``trace.csv``,
``loop.log`` stay there for a look after a failure); the nodes are stopped
before the call returns.
"""

import itertools

import pytest


@pytest.fixture
def dynsim_loop(tmp_path):
    """Return a function that runs a loop like ``run_loop`` and returns its result."""
    from dynsim_ros.testing import run_loop
    counter = itertools.count(1)

    def run(scenario, **kwargs):
        kwargs.setdefault('directory', tmp_path / f'loop{next(counter)}')
        return run_loop(scenario, **kwargs)
    return run
