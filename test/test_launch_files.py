"""
The launch files start what the ``loop`` runner starts, read without launch_ros.

launch and launch_ros are not installed here, so each ``launch/<scenario>.launch.py``
is parsed with :mod:`ast`: its ``Node(...)`` calls must give the runner's
executables, node names, namespace and remaps, and its parameters file must
be the scenario's config in the installed share directory.  The API names
used (``LaunchDescription``, ``launch_ros.actions.Node`` with ``package``,
``executable``, ``name``, ``namespace``, ``parameters``, ``remappings``) are
checked against a fixed list of launch_ros's keyword arguments.
"""

import ast
import os
import pathlib

from conftest import share
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES
import pytest

LAUNCH = pathlib.Path(__file__).resolve().parent.parent / 'launch'

#: Keyword arguments of launch_ros.actions.Node that the launch files may use.
NODE_KEYWORDS = {'package', 'executable', 'name', 'namespace', 'parameters', 'remappings',
                 'output', 'arguments', 'ros_arguments', 'exec_name', 'respawn'}


def _literal_path(call):
    """Return the file parts of ``os.path.join(get_package_share_directory(PKG), ...)``."""
    assert isinstance(call, ast.Call) and ast.unparse(call.func) == 'os.path.join'
    first = call.args[0]
    assert isinstance(first, ast.Call) and ast.unparse(first.func) == \
        'get_package_share_directory'
    package = ast.literal_eval(first.args[0])
    return package, [ast.literal_eval(a) for a in call.args[1:]]


def _parse(name):
    """Return ``(imports, config parts, nodes)`` of one launch file."""
    tree = ast.parse((LAUNCH / f'{name}.launch.py').read_text())
    imports = {(node.module, alias.name) for node in ast.walk(tree)
               if isinstance(node, ast.ImportFrom) for alias in node.names}
    funcs = [f for f in tree.body if isinstance(f, ast.FunctionDef)]
    assert [f.name for f in funcs] == ['generate_launch_description']
    assigns = {t.id: node.value for node in ast.walk(funcs[0])
               if isinstance(node, ast.Assign) for t in node.targets
               if isinstance(t, ast.Name)}
    returns = [n for n in ast.walk(funcs[0]) if isinstance(n, ast.Return)]
    assert len(returns) == 1 and ast.unparse(returns[0].value.func) == 'LaunchDescription'
    nodes = []
    for call in returns[0].value.args[0].elts:
        assert ast.unparse(call.func) == 'Node' and not call.args
        kwargs = {}
        for kw in call.keywords:
            assert kw.arg in NODE_KEYWORDS, kw.arg
            if kw.arg == 'parameters':
                kwargs['parameters'] = [_literal_path(assigns[e.id]) if isinstance(e, ast.Name)
                                        else ast.literal_eval(e) for e in kw.value.elts]
            else:
                kwargs[kw.arg] = ast.literal_eval(kw.value)
        nodes.append(kwargs)
    return imports, nodes


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_launch_file_matches_the_runner(name):
    """Executables, names, namespace, remaps and config are those the runner uses."""
    imports, nodes = _parse(name)
    assert ('launch', 'LaunchDescription') in imports
    assert ('launch_ros.actions', 'Node') in imports
    assert ('ament_index_python.packages', 'get_package_share_directory') in imports
    scenario = load_scenario(name)
    expected = scenario.nodes()
    assert [n['executable'] for n in nodes] == [e.executable for e in expected]
    for node, launch in zip(nodes, expected):
        assert node['package'] == 'dynsim_ros'
        assert node['name'] == launch.name
        assert '/' + node['namespace'].strip('/') == scenario.namespace
        assert [tuple(r) for r in node.get('remappings', [])] == list(launch.remaps)
        (package, parts), = node['parameters']
        assert package == 'dynsim_ros'
        assert parts == ['config', f'scenario_{name}.yaml']
        assert os.path.join(share(), *parts) == scenario.files[0]
        assert os.path.isfile(share(*parts))


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_launch_file_is_installed(name):
    """Each launch file is installed to share/dynsim_ros/launch."""
    assert os.path.isfile(share('launch', f'{name}.launch.py'))


def test_config_keys_select_the_launched_nodes():
    """Every node of a launch file has a block keyed by its fully qualified name."""
    from dynsim_ros.settings.paramfile import read_blocks
    for name in SCENARIO_NAMES:
        _, nodes = _parse(name)
        keys = {key for key, _ in read_blocks(share('config', f'scenario_{name}.yaml'))}
        for node in nodes:
            assert f"/{node['namespace'].strip('/')}/{node['name']}" in keys
