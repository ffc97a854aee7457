"""
Type-check the annotated public API of the core packages with mypy.

``mypy.ini`` at the repository root is the one statement of what is checked (its
``files``) and how strictly; this test runs mypy with it in a fresh interpreter and
reads nothing else.  mypy's cache is ``build/mypy_cache`` (the config's ``cache_dir``),
so a repeated run takes a second or two; a clean one a few more.
"""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'mypy.ini'


def mypy(*paths):
    """Return mypy's run with ``mypy.ini`` on ``paths`` (default: the config's ``files``)."""
    return subprocess.run(
        [sys.executable, '-m', 'mypy', '--config-file', str(CONFIG), *map(str, paths)],
        cwd=ROOT, capture_output=True, text=True, timeout=240)


@pytest.mark.mypy
@pytest.mark.linter
def test_public_api_types():
    """The modules ``mypy.ini`` lists are fully annotated and pass mypy."""
    proc = mypy()
    assert proc.returncode == 0, 'type errors:\n' + proc.stdout + proc.stderr


@pytest.mark.mypy
@pytest.mark.linter
def test_the_config_refuses_an_unannotated_function(tmp_path):
    """The configuration is strict: a checked function without annotations is an error."""
    module = tmp_path / 'unannotated.py'
    module.write_text('def double(x):\n    """Return twice ``x``."""\n    return 2 * x\n')
    proc = mypy(module)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'unannotated.py:1: error: Function is missing a type annotation' in proc.stdout
