"""
What a recording says about the software that made it (ROS-free).

:func:`software` gives the package version (from the installed
``package.xml``, else the distribution metadata) and the git revision of
the source tree when the package runs from a git checkout (a symlink
install), else ``unknown``.
"""

import importlib.metadata
import pathlib
import re
import subprocess

import dynsim_ros


def package_version():
    """Return the dynsim_ros version, or ``unknown``."""
    try:
        from ament_index_python.packages import get_package_share_directory
        xml = pathlib.Path(get_package_share_directory('dynsim_ros')) / 'package.xml'
        match = re.search(r'<version>\s*([^<\s]+)\s*</version>', xml.read_text())
        if match:
            return match.group(1)
    except (ImportError, LookupError, ValueError, OSError):
        pass
    try:
        return importlib.metadata.version('dynsim_ros')
    except importlib.metadata.PackageNotFoundError:
        return 'unknown'


def git_revision():
    """Return the git revision of the package's source tree (``+dirty`` if modified)."""
    here = pathlib.Path(dynsim_ros.__file__).resolve().parent
    try:
        rev = subprocess.run(['git', '-C', str(here), 'rev-parse', 'HEAD'], check=True,
                             capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(['git', '-C', str(here), 'status', '--porcelain', '--', '.'],
                               check=True, capture_output=True, text=True,
                               timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    return f'{rev}+dirty' if dirty else (rev or 'unknown')


def software():
    """Return ``{'package_version': ..., 'git_revision': ...}``."""
    return {'package_version': package_version(), 'git_revision': git_revision()}
