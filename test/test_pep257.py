"""Run ament_pep257 on the package docstrings."""

import pathlib

from ament_pep257.main import main
import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    """Every module, class and function docstring passes ament_pep257."""
    rc = main(argv=[str(ROOT / p) for p in ('dynsim_ros', 'test', 'launch', 'examples')])
    assert rc == 0, 'Found code style errors / warnings'
