"""
The package's imports run only downward, as the layer table of doc/architecture.md says.

The table is the one statement of the layers; this test reads it and checks the code
against it, so a wrong import or a wrong table fails here.
"""

import ast
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGE = ROOT / 'dynsim_ros'
ROW = re.compile(r'^\| (\d+) \| `([\w.]+)` \| (yes|no) \|', re.M)
#: Top-level modules of ROS 2 itself (a ROS-free module imports none of them).
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'std_msgs', 'sensor_msgs', 'std_srvs',
               'diagnostic_msgs', 'rosgraph_msgs', 'builtin_interfaces', 'launch',
               'launch_ros', 'simulation_interfaces', 'rosidl_runtime_py', 'action_msgs')


def layers():
    """Return ``{unit: (layer, ros)}`` from doc/architecture.md's layer table."""
    text = (ROOT / 'doc' / 'architecture.md').read_text()
    return {unit: (int(layer), ros == 'yes') for layer, unit, ros in ROW.findall(text)}


def modules():
    """Return ``{dotted module name: path}`` of every module of the package."""
    found = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        found['.'.join(parts)] = path
    return found


def unit_of(module, table):
    """Return the most specific unit of the table that holds ``module`` (or None)."""
    name = module.removeprefix('dynsim_ros.')
    best = None
    for unit in table:
        if (name == unit or name.startswith(unit + '.')) and (
                best is None or len(unit) > len(best)):
            best = unit
    return best


def imports(path):
    """Return every ``dynsim_ros`` and top-level module ``path`` imports, at any depth."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            if node.module.startswith('dynsim_ros'):
                found.update(f'{node.module}.{alias.name}' for alias in node.names)
    return found


def test_the_table_is_read():
    """The table has every package of dynsim_ros, each once."""
    table = layers()
    packages = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / '__init__.py').exists()}
    top = {unit.split('.')[0] for unit in table}
    assert packages <= top | {'loop'}, packages - top
    assert {'params', 'nodes', 'loop.online', 'cli'} <= set(table)


def test_every_module_belongs_to_a_row():
    """No module of the package is outside the table (a new package needs its row)."""
    table = layers()
    loose = [m for m in modules() if m not in ('dynsim_ros', 'dynsim_ros.loop')
             and unit_of(m, table) is None]
    assert loose == []


def test_imports_run_only_downward():
    """Each import goes to the module's own package or to a lower layer."""
    table = layers()
    wrong = []
    for module, path in modules().items():
        unit = unit_of(module, table)
        if unit is None:
            continue
        for target in imports(path):
            if not target.startswith('dynsim_ros.'):
                continue
            other = unit_of(target, table)
            if other is None or other == unit:
                continue
            if table[other][0] >= table[unit][0]:
                wrong.append(f'{module} (layer {table[unit][0]}, {unit}) imports {target} '
                             f'(layer {table[other][0]}, {other})')
    assert wrong == [], '\n'.join(wrong)


def test_ros_free_rows_import_no_ros():
    """A module of a row marked "no" names no ROS module in any import."""
    table = layers()
    wrong = []
    for module, path in modules().items():
        unit = unit_of(module, table)
        if unit is None or table[unit][1]:
            continue
        for target in imports(path):
            if target.split('.')[0] in ROS_MODULES:
                wrong.append(f'{module} imports {target}')
    assert wrong == [], '\n'.join(wrong)


@pytest.mark.timeout(120)
def test_importing_the_ros_free_rows_loads_no_rclpy():
    """Importing every module of the ROS-free rows, transitively, leaves rclpy unloaded."""
    table = layers()
    names = [m for m in modules() if unit_of(m, table) and not table[unit_of(m, table)][1]]
    code = ('import importlib, sys\n'
            f'for name in {names!r}:\n'
            '    importlib.import_module(name)\n'
            'loaded = sorted(m for m in sys.modules if m.split(".")[0] in '
            f'{ROS_MODULES!r})\n'
            'print(" ".join(loaded))\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=110)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == '', f'loaded: {proc.stdout}'
