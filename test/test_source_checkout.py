"""Without the ament index (a source checkout, the mutation copies) the scenarios are found."""

import sys

from dynsim_ros.loop.scenario import config_path, package_share, SCENARIO_NAMES


def test_without_the_ament_index_the_checkout_directory_holds_the_scenarios(monkeypatch):
    """``package_share`` falls back to the directory that has ``config/``, the checkout's."""
    monkeypatch.setitem(sys.modules, 'ament_index_python.packages', None)   # ImportError
    share = package_share()
    assert (share / 'config').is_dir(), share
    for name in SCENARIO_NAMES:
        assert config_path(name).is_file(), config_path(name)
