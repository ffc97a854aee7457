"""
Recording runs as rosbag2 MCAP bags, reading them back, the report from a bag, plots.

The bags are read back with readers that are not the code under test:
rosbags' rosbag2 reader for the container (``metadata.yaml``, channels,
counts), mcap's own stream reader for a truncated file, mcap_ros2's
``ros2msg`` parser for the schemas, and rclpy's ``deserialize_message`` for
the messages.  The reference counts are what this test itself published, or
received on raw subscriptions of its own.
"""

import os
import pathlib
import signal
import struct
import subprocess
import threading
import time

from conftest import catch_up_file, installed
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging.evaluation import evaluate
from dynsim_ros.loop.output.plots import plot_run, PlotError
from dynsim_ros.loop.scenario import load_scenario
from dynsim_ros.recording.bag import BagWriter, read_bag
from dynsim_ros.recording.msgdefs import message_definition, SEPARATOR, type_hash
import pytest
import yaml

FLOAT64 = 'std_msgs/msg/Float64'


def _float64_cdr(value):
    """Return the CDR bytes of a std_msgs/Float64 as rclpy serialises it."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    return serialize_message(Float64(data=value))


def _rosbags_read(directory):
    """Return ``{topic: (type, metadata count, [raw bytes])}`` read with rosbags."""
    from rosbags.rosbag2 import Reader
    out = {}
    with Reader(directory) as reader:
        for con in reader.connections:
            out[con.topic] = (con.msgtype, con.msgcount, [])
        for con, _, raw in reader.messages():
            out[con.topic][2].append(bytes(raw))
    return out


def test_definitions_hold_every_nested_type_once_and_parse_independently():
    """A ros2msg schema: the .msg text, then each used type once; mcap_ros2 decodes with it."""
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    text = message_definition('sensor_msgs/msg/JointState')
    assert text.count(f'{SEPARATOR}\nMSG: std_msgs/Header\n') == 1
    assert text.count(f'{SEPARATOR}\nMSG: builtin_interfaces/Time\n') == 1
    assert text.count('MSG: ') == 2
    msg = JointState(name=['level', 'x'], position=[0.25, -1.5])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    decoded = generate_dynamic('sensor_msgs/msg/JointState', text)[
        'sensor_msgs/msg/JointState'](serialize_message(msg))
    assert list(decoded.name) == ['level', 'x'] and list(decoded.position) == [0.25, -1.5]
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (12, 345)
    diag = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    for nested in ('std_msgs/Header', 'diagnostic_msgs/DiagnosticStatus',
                   'diagnostic_msgs/KeyValue', 'builtin_interfaces/Time'):
        assert diag.count(f'MSG: {nested}\n') == 1
    assert type_hash(FLOAT64).startswith('RIHS01_')


def test_bag_round_trip_with_an_independent_reader(tmp_path):
    """Counts, types, bytes and both timestamps survive; metadata.yaml is rosbag2's v9."""
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    writer.add_topic('/a/x', FLOAT64)
    writer.add_topic('/a/y', FLOAT64)
    sent = {'/a/x': [_float64_cdr(0.5 * i) for i in range(7)],
            '/a/y': [_float64_cdr(-float(i)) for i in range(3)]}
    t = 1_700_000_000_000_000_000
    for topic, items in sent.items():
        for i, data in enumerate(items):
            writer.write(topic, data, t + 1000 * i + 7, t + 1000 * i)
    writer.add_metadata('dynsim_test', {'key': 'value'})
    writer.close()
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap'] and info['message_count'] == 10
    got = _rosbags_read(bag)
    topics = {k: (v[0], v[1]) for k, v in got.items()}
    assert topics == {'/a/x': (FLOAT64, 7), '/a/y': (FLOAT64, 3)}
    assert got['/a/x'][2] == sent['/a/x'] and got['/a/y'][2] == sent['/a/y']
    from mcap.reader import make_reader
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        times = [(m.log_time, m.publish_time) for _, c, m in reader.iter_messages()
                 if c.topic == '/a/y']
        names = {m.name: m.metadata for m in reader.iter_metadata()}
    assert times == [(t + 7, t), (t + 1007, t + 1000), (t + 2007, t + 2000)]
    assert names['dynsim_test'] == {'key': 'value'} and 'rosbag2' in names


def test_writer_refuses_an_existing_directory(tmp_path):
    """A bag is never written over another."""
    (tmp_path / 'old').mkdir()
    (tmp_path / 'old' / 'file').write_text('x')
    from dynsim_ros.recording.bag import BagError
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'old')


def _stream_messages(path):
    """Return the messages mcap's stream reader yields before the file breaks off."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    out = []
    try:
        with open(path, 'rb') as stream:
            for record in StreamReader(stream).records:
                if isinstance(record, Message):
                    out.append(record)
    except Exception:   # noqa: B902 - a truncated file ends with some read error
        pass
    return out


def test_a_file_cut_after_a_flush_is_readable_up_to_the_last_chunk(tmp_path):
    """Without its summary (the writer died), the flushed chunks still read."""
    bag = tmp_path / 'bag'
    writer = BagWriter(bag, flush_period=3600.0)
    writer.add_topic('/x', FLOAT64)
    for i in range(50):
        writer.write('/x', _float64_cdr(float(i)), 1000 + i)
    writer.flush()
    flushed = (bag / 'bag_0.mcap').stat().st_size
    for i in range(50, 60):
        writer.write('/x', _float64_cdr(float(i)), 1000 + i)
    # What a kill -9 leaves: the file as flushed, plus half a record.
    data = (bag / 'bag_0.mcap').read_bytes()[:flushed] + b'\x05\x00\x01'
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data)
    assert len(_stream_messages(cut)) == 50
    messages, _, complete = read_bag(cut)
    assert not complete and [struct.unpack('<d', m.data[4:])[0] for m in messages] == \
        [float(i) for i in range(50)]
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == 50   # rewritten at the flush


@pytest.mark.parametrize('suffix, magic', [('.png', b'\x89PNG'), ('.svg', b'<svg'),
                                           ('.pdf', b'%PDF')])
def test_plots_of_offline_runs_have_the_format_of_their_extension(tmp_path, suffix, magic):
    """Setpoint and disturbance scenarios both draw; the file type follows the name."""
    for name in ('tank', 'table'):
        scenario = load_scenario(name, duration=2.0)
        trace = offline.run(scenario)
        passive = None
        peak = None
        if scenario.disturbance_input:
            passive = offline.run(scenario, transport='none', controller_on=False)
            peak = offline.passive_peak(scenario)[0]
        path = tmp_path / f'{name}{suffix}'
        plot_run(path, scenario, trace, evaluate(scenario, trace, peak), passive=passive)
        head = path.read_bytes()[:400]
        assert path.stat().st_size > 5000 and magic in head


def test_plot_refuses_an_unknown_extension(tmp_path):
    """A .jpg is not guessed at: one clear message."""
    scenario = load_scenario('tank', duration=1.0)
    trace = offline.run(scenario)
    with pytest.raises(PlotError, match=r'\.png, \.svg, \.pdf'):
        plot_run(tmp_path / 'x.jpg', scenario, trace, evaluate(scenario, trace))


def test_simulate_plot_writes_a_png(tmp_path):
    """``simulate --plot`` draws the run next to its CSV."""
    png = tmp_path / 'run.png'
    res = subprocess.run([installed('simulate'), 'two_tank', '--duration', '5', '--input',
                          'inflow1=step:0,0.001,1', '--csv', str(tmp_path / 'run.csv'),
                          '--plot', str(png)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert png.read_bytes()[:4] == b'\x89PNG' and png.stat().st_size > 5000


def test_record_bad_arguments_are_one_line_and_status_2(tmp_path):
    """No -o, an existing bag, a malformed namespace: one error line each."""
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'f').write_text('')
    for argv in ([], ['-o', str(tmp_path / 'full')],
                 ['-o', str(tmp_path / 'new'), '--namespace', '1bad']):
        res = subprocess.run([installed('record'), *argv], capture_output=True, text=True,
                             timeout=30)
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('record: error:'), res.stderr
    assert not (tmp_path / 'new').exists()


class _Publisher:
    """A node of the test's own that publishes Float64 on /rec_test/x and counts."""

    def __init__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import Float64
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node('rec_test_pub', namespace='/rec_test',
                                      context=self.context)
        self.pub = self.node.create_publisher(Float64, 'x', 100)
        from rosgraph_msgs.msg import Clock
        self.clock_pub = self.node.create_publisher(Clock, '/clock', 10)
        self.clock_msg = Clock
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sent = []
        self.msg = Float64

    def wait_for_subscriber(self, timeout=20.0):
        """Wait until the recorder's subscriptions are matched."""
        deadline = time.monotonic() + timeout
        while self.pub.get_subscription_count() < 1 or self.clock_pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, 'the recorder did not subscribe'
            self.executor.spin_once(timeout_sec=0.05)

    def publish(self, n, period=0.01):
        """Publish ``n`` messages, and a /clock message with every tenth."""
        for _ in range(n):
            value = float(len(self.sent))
            self.pub.publish(self.msg(data=value))
            if len(self.sent) % 10 == 0:
                clock = self.clock_msg()
                clock.clock.sec = len(self.sent)
                self.clock_pub.publish(clock)
            self.sent.append(value)
            time.sleep(period)

    def close(self):
        """Shut the node down."""
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.mark.ros
@pytest.mark.parametrize('stop', [signal.SIGTERM, signal.SIGINT])
def test_sigterm_to_record_leaves_a_complete_bag(tmp_path, stop):
    """Every message published after the match is in the bag, /clock too; rosbags reads it."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64
    bag = tmp_path / 'bag'
    pub = _Publisher()
    proc = subprocess.Popen([installed('record'), '-o', str(bag), '--namespace', '/rec_test'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pub.wait_for_subscriber()
        pub.publish(60)
        time.sleep(0.5)
        proc.send_signal(stop)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        pub.close()
    assert proc.returncode == 0, err
    got = _rosbags_read(bag)
    msgtype, count, raws = got['/rec_test/x']
    assert msgtype == FLOAT64 and count == len(pub.sent) == 60
    assert [deserialize_message(r, Float64).data for r in raws] == pub.sent
    assert got['/clock'][:2] == ('rosgraph_msgs/msg/Clock', 6)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {'/rec_test/x': 60, '/clock': 6} and info['message_count'] == 66


@pytest.mark.ros
def test_kill_9_leaves_an_mcap_readable_up_to_the_last_chunk(tmp_path):
    """A recorder killed without warning has flushed what arrived before its last flush."""
    bag = tmp_path / 'bag'
    pub = _Publisher()
    proc = subprocess.Popen([installed('record'), '-o', str(bag), '--namespace', '/rec_test'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        pub.wait_for_subscriber()
        pub.publish(40)
        time.sleep(2.5)          # more than the flush period (1 s) with some margin
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        pub.close()
    from mcap.records import Channel
    from mcap.stream_reader import StreamReader
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        channels = {}
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
        except Exception:   # noqa: B902 - the file breaks off
            pass
    messages = [m for m in _stream_messages(bag / 'bag_0.mcap')
                if channels[m.channel_id] == '/rec_test/x']
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64
    assert [deserialize_message(m.data, Float64).data for m in messages] == pub.sent


class _Listener:
    """The test's own raw subscriptions to every topic of a namespace and /diagnostics."""

    def __init__(self, namespace, known=()):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node('rec_test_listener', context=self.context)
        self.namespace = namespace
        self.received = {}
        self.types = {}
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        for topic, type_name in known:
            self._subscribe(topic, type_name)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _subscribe(self, topic, type_name):
        """Subscribe to one topic, raw."""
        import importlib
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.types[topic] = type_name
        pkg, _, name = type_name.split('/')
        cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
        self.received[topic] = []
        self.node.create_subscription(
            cls, topic, lambda data, t=topic: self.received[t].append(bytes(data)),
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)

    def _spin(self):
        """Spin and subscribe to new topics as they appear."""
        last = 0.0
        while not self.stop.is_set():
            if time.monotonic() - last > 0.05:
                last = time.monotonic()
                for topic, types in self.node.get_topic_names_and_types():
                    if topic not in self.types and (
                            topic.startswith(self.namespace + '/') or topic == '/diagnostics'):
                        self._subscribe(topic, types[0])
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        """Stop spinning and shut down."""
        import rclpy
        self.stop.set()
        self.thread.join(timeout=5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _contiguous_in(part, whole):
    """Return whether ``part`` is a contiguous run of ``whole``."""
    return any(whole[i:i + len(part)] == part for i in range(len(whole) - len(part) + 1))


def _aligned(recorded, heard):
    """
    Return whether the recording is one contiguous run of what the test heard.

    A publisher is matched to each subscriber on its own, so either may miss
    a publisher's first messages: the recording may start with messages the
    test missed (its subscriptions may come late on a loaded machine), and
    then it must go on as the test's list does from its start, to its end
    or to the end of the recording.
    """
    if not recorded or not heard:
        return False
    if _contiguous_in(recorded, heard):
        return True
    return any(heard[:len(recorded) - k] == recorded[k:] for k in range(1, len(recorded)))


def _by_source(topic, raws):
    """Split /diagnostics by the publishing node (its status names), other topics not."""
    if topic != '/diagnostics':
        return {'': raws}
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    out = {}
    for raw in raws:
        names = tuple(s.name for s in deserialize_message(raw, DiagnosticArray).status)
        out.setdefault(names, []).append(raw)
    return out


def _mismatch(topic, recorded, heard):
    """Describe how a recording differs from what the test heard."""
    import difflib
    ops = difflib.SequenceMatcher(None, recorded, heard, autojunk=False).get_opcodes()
    return f'{topic}: {len(recorded)} recorded, {len(heard)} heard; ' + str(
        [op for op in ops if op[0] != 'equal'][:8])


def _report_lines(text):
    """Return the report lines of loop/report output (not the progress lines)."""
    return [ln for ln in text.splitlines() if not ln.startswith('[')
            and not ln.startswith('plot written')]


@pytest.mark.ros
@pytest.mark.slow
def test_loop_record_is_complete_and_report_reprints_the_live_numbers(tmp_path):
    """
    ``loop tank --record`` writes every topic as published; ``report`` on it says the same.

    The test listens to the same topics itself, from before the loop starts
    to after it ends: each recorded topic must be one contiguous run of what
    the test received (nothing lost, nothing reordered, the same bytes),
    with the same type; no plant frame of the judged window is missing.
    """
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    png = tmp_path / 'tank.png'
    known = [(f'/tank/{t}', FLOAT64) for t in (
        'setpoint', 'measurement', 'command', 'level', 'outflow', 'spill')] + [
        ('/tank/state', 'sensor_msgs/msg/JointState'),
        ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')]
    # One run, healthy or not (a loaded machine may make it exit 3): what is checked is
    # that the bag holds what was published and the report says what loop said. The
    # plant catches up stalls of up to 3 s, so the judged window keeps every frame.
    budget = catch_up_file(tmp_path, '/tank/tank')
    bag = tmp_path / 'tank_bag'
    listener = _Listener('/tank', known)
    try:
        res = subprocess.run([installed('loop'), 'tank', '--duration', '3', '--record',
                              str(bag), '--plot', str(png), '--params-file', str(budget)],
                             capture_output=True, text=True, timeout=180)
        time.sleep(0.5)  # the last messages in flight reach the listener too
    finally:
        listener.close()
    assert res.returncode in (0, 3), res.stdout + res.stderr
    got = _rosbags_read(bag)
    expected = {'/tank/setpoint', '/tank/measurement', '/tank/command', '/tank/level',
                '/tank/outflow', '/tank/spill', '/tank/state', '/diagnostics'}
    assert expected <= set(got)
    for topic, (msgtype, count, raws) in got.items():
        if topic not in listener.types:
            # In the graph but not of the loop (a /clock of an ended process that
            # discovery still lists, on a shared test domain): recorded, and empty.
            assert count == 0, (topic, count)
            continue
        assert msgtype == listener.types[topic], topic
        assert count == len(raws) and (count > 0 or topic not in expected), topic
        if not raws:
            continue
        for source, recorded in _by_source(topic, raws).items():
            heard = _by_source(topic, listener.received[topic]).get(source, [])
            assert _aligned(recorded, heard), _mismatch(f'{topic} {source}', recorded, heard)
    # In the judged window (3 s from the setpoint step) every plant frame is in the bag.
    from std_msgs.msg import Float64
    messages, _, _ = read_bag(bag)
    step_ns = next(m.log_time for m in messages if m.topic == '/tank/setpoint'
                   and deserialize_message(m.data, Float64).data > 0.1)
    ns = []
    for raw in got['/tank/state'][2]:
        stamp = deserialize_message(raw, JointState).header.stamp
        ns.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
    window = [t for t in ns if step_ns <= t <= step_ns + 3_000_000_000]
    steps = {round((b - a) / 1e7) for a, b in zip(window, window[1:])}
    assert len(window) >= 295 and steps == {1}, f'frames missing: steps of {steps} x 10 ms'
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {topic: v[1] for topic, v in got.items()}
    assert png.read_bytes()[:4] == b'\x89PNG'

    rep = subprocess.run([installed('report'), str(bag)], capture_output=True, text=True,
                         timeout=60)
    assert rep.returncode == res.returncode, rep.stderr
    live = _report_lines(res.stdout)
    verdict = '  run HEALTHY' if res.returncode == 0 else '  run NOT HEALTHY'
    assert verdict in live and 'metrics:' in live
    assert _report_lines(rep.stdout) == live

    # The same messages in a bag written by another rosbag2 writer (rosbags', as
    # `ros2 bag record` would leave it: no run description), judged with --scenario.
    other = tmp_path / 'plain'
    _rewrite_with_rosbags(bag, other)
    rep2 = subprocess.run([installed('report'), str(other), '--scenario', 'tank',
                           '--duration', '3'], capture_output=True, text=True, timeout=60)
    assert rep2.returncode == res.returncode, rep2.stderr
    lines = _report_lines(rep2.stdout)
    assert lines[-1] == "  (the nodes' exit statuses are not in this recording)"
    assert lines[:-1] == live


def _rewrite_with_rosbags(source, target):
    """Copy a bag's messages (log times and bytes) into a new bag written by rosbags."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    messages, _, _ = read_bag(source)
    with Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for msg in messages:
            if msg.topic not in connections:
                connections[msg.topic] = writer.add_connection(msg.topic, msg.type_name,
                                                               typestore=store)
            writer.write(connections[msg.topic], msg.log_time, msg.data)
    assert pathlib.Path(target, 'metadata.yaml').is_file()


def test_report_errors_are_one_line_and_status_2(tmp_path):
    """No bag there, a bag without a run description and no --scenario, a bad --plot."""
    plain = tmp_path / 'plain'
    writer = BagWriter(plain)
    writer.add_topic('/tank/setpoint', FLOAT64)
    writer.write('/tank/setpoint', _float64_cdr(0.0), 1000)
    writer.close()
    cases = [([str(tmp_path / 'none')], 'no bag at'),
             ([str(plain)], 'give the scenario with --scenario'),
             ([str(plain), '--plot', 'x.gif'], 'the extension must be one of'),
             ([str(plain), '--scenario', 'nosuch'], 'neither a scenario name')]
    for argv, text in cases:
        res = subprocess.run([installed('report'), *argv], capture_output=True, text=True,
                             timeout=60)
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2 and len(lines) == 1 and text in lines[0], res.stderr
        assert lines[0].startswith('report: error:')


def test_crossing_times_mark_the_reported_rise_time():
    """The plot's 10 % and 90 % marks are where step_info measures its rise time."""
    import numpy as np
    from dynsim_ros.metrics import crossing_time, step_info
    t = np.linspace(1.0, 3.0, 201)
    y = 2.0 * (1.0 - np.exp(-(t - 1.0) / 0.3))
    t10 = crossing_time(t, y, 0.0, 2.0, 0.1)
    t90 = crossing_time(t, y, 0.0, 2.0, 0.9)
    assert t10 == pytest.approx(0.3 * np.log(1 / 0.9), abs=1e-4)
    assert t90 == pytest.approx(0.3 * np.log(10.0), abs=1e-3)
    assert t90 - t10 == pytest.approx(step_info(t, y, 0.0, 2.0)['rise_time'], abs=1e-12)


def test_loop_record_and_plot_arguments_are_checked_before_running(tmp_path):
    """An existing bag, --record with --offline, an unknown plot format: one line, status 2."""
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'f').write_text('')
    cases = [(['tank', '--record', str(tmp_path / 'full')], 'already exists'),
             (['tank', '--offline', '--record', str(tmp_path / 'new')], 'drop --offline'),
             (['tank', '--offline', '--plot', str(tmp_path / 'x.gif')], '.png, .svg, .pdf')]
    for argv, text in cases:
        res = subprocess.run([installed('loop'), *argv], capture_output=True, text=True,
                             timeout=60)
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2 and len(lines) == 1 and text in lines[0], res.stderr
        assert 'starting' not in res.stdout
    assert not (tmp_path / 'new').exists()
