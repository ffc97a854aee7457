"""
Parameter files as rcl reads them: launch_ros's own files, and what a plain rclpy node gets.

``ros2 launch`` runs a launch file whose ``launch_ros.actions.Node`` entries
get dict parameters of every type (launch_ros writes each dict to a
``/tmp/launch_params_*`` file with ``yaml.dump``, lists tagged
``!!python/tuple``).  The node is ``param_probe.py``, plain rclpy: it prints
the text of each file it was given and every value rcl parsed from them.
Our reader (``dynsim_ros.params.paramfile``) must give the same values and
types from the same text.  Files written by hand cover the spellings
launch_ros does not write; files rcl refuses keep our one-line error.
"""

import json
import math
import os
import pathlib
import subprocess
import sys
import time

from conftest import ctrl_c, installed, kill_with_stacks
from dynsim_ros.loop.online.processes import kill_tree
from dynsim_ros.params.paramfile import load_parameters, ParamFileError, read_blocks
import pytest

PROBE = pathlib.Path(__file__).resolve().parent / 'param_probe.py'

#: Dict parameters of every type launch_ros takes, as a user writes them.
PARAMS = {
    'flag': True, 'off': False, 'count': 3, 'negative': -7, 'big': 2 ** 40,
    'gain': 1.5, 'tiny': 1e-05, 'whole': 2.0, 'huge': 1e300,
    'name': 'hello', 'spaced': 'a b', 'yes_text': 'yes', 'number_text': '1e-3',
    'empty_text': '', 'list_text': '[]',
    'flags': [True, False, True], 'counts': [1, 2, 3], 'gains': [0.5, 1e-05, -2.0],
    'mixed_numbers': [1, 2.5], 'one_float': [0.0002], 'one_int': [7], 'one_flag': [False],
    'names': ['a', 'b c'], 'words': ['yes', 'off', 'plain'], 'one_name': ['x'],
    'nested': {'kp': 0.5, 'deep': {'names': ['x', 'z'], 'on': True}},
    # yaml.dump leaves 'y' unquoted and rcl reads a plain y as true: so do we.  (In a
    # list, ['x', 'y'], rcl refuses the file: a string and a bool.)
    'axis': 'y',
}

#: rclpy's Parameter.Type name of each Python type our reader returns.
_TYPE = {bool: 'BOOL', int: 'INTEGER', float: 'DOUBLE', str: 'STRING'}


def ros_view(value):
    """
    Return ``[TYPE, value]`` for one value of our reader, as ``param_probe.py`` prints rcl's.

    An empty list is ``NOT_SET``: rcl has no typed empty array (and our
    nodes read a list parameter that is not set as the empty list).
    """
    if isinstance(value, list):
        if not value:
            return ['NOT_SET', None]
        kinds = {_TYPE[type(v)] for v in value}
        assert len(kinds) == 1, f'a list of mixed types rcl would refuse: {value!r}'
        return [kinds.pop() + '_ARRAY', value]
    return [_TYPE[type(value)], value]


def same(a, b):
    """Return whether two printed values are equal, NaN equal to NaN, types compared."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def ours(texts, node, tmp_path):
    """Return ``{name: [TYPE, value]}`` our reader gives ``node`` from the files' texts."""
    values = {}
    for i, text in enumerate(texts):
        path = tmp_path / f'given_{i}.yaml'
        path.write_text(text)
        values.update(load_parameters(str(path), node))
    return {name: ros_view(value) for name, value in values.items()}


def write_launch(path, nodes):
    """Write a Python launch file of one ``launch_ros.actions.Node(...)`` per entry; return it."""
    body = ''.join(f"        Node({node}, output='screen'),\n" for node in nodes)
    path.write_text('from launch import LaunchDescription\n'
                    'from launch_ros.actions import Node\n\n\n'
                    'def generate_launch_description():\n'
                    f'    return LaunchDescription([\n{body}    ])\n')
    return path


def probes(output):
    """Return every JSON report ``param_probe.py`` printed in ``output``."""
    return [json.loads(line.split('PROBE ', 1)[1]) for line in output.splitlines()
            if 'PROBE {' in line]


def assert_same(report, tmp_path):
    """Our reader gives every value rcl gave the probe, with its type, and no other."""
    mine = ours(report['files'], report['node'], tmp_path)
    rcl = report['overrides']
    assert sorted(mine) == sorted(rcl), (report['files'], mine, rcl)
    wrong = {name: (mine[name], rcl[name]) for name in rcl if not same(mine[name], rcl[name])}
    assert not wrong, (report['files'], wrong)


@pytest.mark.ros
@pytest.mark.ros_tools('ros2', 'launch_ros')
def test_files_launch_ros_writes_read_as_rcl_reads_them(tmp_path):
    """Dict parameters of every type, by ros2 launch: our values are rcl's, type for type."""
    probe = f'executable={sys.executable!r}, arguments=[{str(PROBE)!r}]'
    launch_file = write_launch(tmp_path / 'probe.launch.py', [
        f"{probe}, name='probe', namespace='ns', parameters=[{PARAMS!r}]",
        f"{probe}, parameters=[{PARAMS!r}, {{'count': 4}}]"])
    proc = subprocess.run(['ros2', 'launch', str(launch_file)], capture_output=True, text=True,
                          timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    reports = sorted(probes(out), key=lambda r: r['node'])
    assert [r['node'] for r in reports] == ['/ns/probe', '/param_probe'], out
    named, anonymous = reports
    # launch_ros keys a named node's file by its name, an unnamed one's by /**, and tags
    # its lists: the files of the issue.
    assert named['files'][0].startswith('/ns/probe:\n'), named['files']
    assert anonymous['files'][0].startswith('/**:\n'), anonymous['files']
    assert all('!!python/tuple' in r['files'][0] for r in reports)
    for report in reports:
        assert_same(report, tmp_path)
    assert named['overrides']['one_float'] == ['DOUBLE_ARRAY', [0.0002]]
    assert named['overrides']['nested.deep.on'] == ['BOOL', True]
    assert anonymous['overrides']['count'] == ['INTEGER', 4]
    assert named['overrides']['axis'] == ['BOOL', True]


#: Spellings launch_ros does not write, each typed by rcl (the probe) and by us.
HAND_WRITTEN = """\
/**:
  ros__parameters:
    bools: [y, N, yes, Off, TRUE, on]
    ints: [010, 0x1F, -0x10, +3, 0]
    floats: [1e3, 1., .5, inf, -Infinity, .nan, -.INF, 08, 0x1p3, 99999999999999999999]
    strings: [null, ~, 1_000, 2001-12-14, '1:30', 1e400, 0b101, 'true', "7"]
    empty: []
    empty_tuple: !!python/tuple []
    tagged_str: !!str 12
    tagged_float: !!float 3
    tagged_bool: !!bool yes
    quoted_int: !!int "4"
    on: 1
    null: 2.5
/ns/probe:
  ros__parameters:
    y: n
    octal: 0777
    text: plain words
/*/probe:
  ros__parameters:
    wild: 0.25
"""


@pytest.mark.ros
def test_hand_written_spellings_read_as_rcl_reads_them(tmp_path):
    """Bool, int and float spellings, strings that look like values, tags, empty lists."""
    path = tmp_path / 'hand.yaml'
    path.write_text(HAND_WRITTEN)
    proc = subprocess.run([sys.executable, str(PROBE), '--ros-args', '-r', '__ns:=/ns',
                           '-r', '__node:=probe', '--params-file', str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    [report] = probes(proc.stdout)
    assert_same(report, tmp_path)
    rcl = report['overrides']
    # A few spelled out, so that a reader and rcl wrong the same way cannot pass.
    assert rcl['bools'] == ['BOOL_ARRAY', [True, False, True, False, True, True]]
    assert rcl['ints'] == ['INTEGER_ARRAY', [8, 31, -16, 3, 0]]
    assert rcl['strings'][1][:3] == ['null', '~', '1_000']
    assert rcl['empty'] == ['NOT_SET', None]
    assert rcl['octal'] == ['INTEGER', 511] and rcl['wild'] == ['DOUBLE', 0.25]


#: Files rcl refuses, and a word of the one line our node prints for each.
REFUSED = [
    ('mixed', '/**:\n  ros__parameters:\n    failsafe_inputs: !!python/tuple\n'
              "    - 'yes'\n    - 1e-3\n", 'Sequence should be of same type'),
    ('wildcard_in_name', '/**/tank*:\n  ros__parameters:\n    area: 1.0\n',
     'node name must not contain'),
    ('no_value', '/**:\n  ros__parameters:\n    area:\n', 'No value at line 3'),
    ('not_yaml', '/**:\n  ros__parameters:\n    area: [1.0\n', 'is not valid YAML (line 4'),
]


@pytest.mark.ros
def test_files_rcl_refuses_keep_our_one_line_error(tmp_path):
    """Files rcl refuses in rclpy.init: our plant says so in one line naming the file, exit 2."""
    cases = []
    for name, text, _ in REFUSED:
        path = tmp_path / f'{name}.yaml'
        path.write_text(text)
        cases.append((subprocess.Popen(
            [sys.executable, str(PROBE), '--ros-args', '--params-file', str(path)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), subprocess.Popen(
            [installed('tank_plant'), '--ros-args', '--params-file', str(path)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
    try:
        for (name, _, word), (probe, plant) in zip(REFUSED, cases):
            _, probe_err = probe.communicate(timeout=60)
            out, err = plant.communicate(timeout=60)
            assert probe.returncode != 0, (name, 'rcl took it')
            assert "Couldn't parse params file" in probe_err, probe_err
            assert plant.returncode == 2 and out == '' and 'Traceback' not in err, (name, err)
            line = err.strip().splitlines()[-1]
            assert line.startswith('tank_plant: error: ') and f'{name}.yaml' in line, err
            assert word in line, (name, line)
    finally:
        for proc in (p for pair in cases for p in pair if p.poll() is None):
            kill_tree(proc)
    with pytest.raises(ParamFileError, match='not valid YAML'):
        read_blocks(str(tmp_path / 'not_yaml.yaml'))


@pytest.mark.ros
@pytest.mark.ros_tools('ros2', 'launch_ros')
def test_user_launch_file_with_a_list_parameter_starts_the_plant(tmp_path):
    """The issue's launch file: tank_plant with failsafe_inputs [0.0002] runs; Ctrl-C ends it."""
    launch_file = write_launch(tmp_path / 'user.launch.py', [
        "package='dynsim_ros', executable='tank_plant', "
        "parameters=[{'failsafe_inputs': [0.0002]}]"])
    log = open(tmp_path / 'launch.log', 'w+')
    launch = subprocess.Popen(['ros2', 'launch', str(launch_file)], stdout=log,
                              stderr=subprocess.STDOUT, text=True,
                              env=dict(os.environ, PYTHONFAULTHANDLER='1'),
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while 'tank plant: integrator' not in (tmp_path / 'launch.log').read_text():
            assert launch.poll() is None, (tmp_path / 'launch.log').read_text()
            assert time.monotonic() < deadline, (tmp_path / 'launch.log').read_text()
            time.sleep(0.2)
        # The CLI finds the node once discovery has reached it, which may be after its
        # start-up line: ask again while it says "Node not found" (not our answer).
        while True:
            got = subprocess.run(['ros2', 'param', 'get', '/tank', 'failsafe_inputs'],
                                 capture_output=True, text=True, timeout=60)
            if 'Node not found' not in got.stderr or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        assert got.returncode == 0 and '0.0002' in got.stdout, got.stdout + got.stderr
    finally:
        ctrl_c(launch)
        try:
            code = launch.wait(30.0)
        except subprocess.TimeoutExpired:
            kill_with_stacks(launch)        # launch and the plant, their stacks logged
            code = launch.returncode
        log.close()
    text = (tmp_path / 'launch.log').read_text()
    assert 'Traceback' not in text and '[ERROR]' not in text, text
    assert code == 0 and 'process has finished cleanly' in text, text
