"""Without the ament index, the scenarios are found in the source checkout."""

import pathlib
import sys

import dynsim_ros
from dynsim_ros.loop.scenario import config_path, package_share


def test_source_checkout_share_is_the_repository_root(monkeypatch):
    """No ``ament_index_python``: the share directory is the one holding ``dynsim_ros/``."""
    monkeypatch.setitem(sys.modules, 'ament_index_python.packages', None)   # import fails
    # The checkout's root is the parent of the imported package's directory.
    root = pathlib.Path(dynsim_ros.__file__).resolve().parent.parent
    assert package_share() == root
    assert config_path('tank') == root / 'config' / 'scenario_tank.yaml'
    assert config_path('tank').is_file()
