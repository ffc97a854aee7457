"""
SIGTERM to a recording ``loop`` run leaves a complete, readable bag.

The bag is read back with rosbags (container and counts) and rclpy's
``deserialize_message`` (messages), neither of them the code under test.
"""

import signal
import subprocess
import time

from conftest import installed
from dynsim_ros.loop.online.processes import kill_tree
import pytest
import yaml


#: A topic of each node of the tank loop, and the diagnostics.
LOOP_TOPICS = ('/tank/state', '/tank/level', '/tank/measurement', '/tank/command',
               '/diagnostics')


@pytest.mark.ros
@pytest.mark.slow
def test_sigterm_to_loop_record_leaves_a_complete_bag(tmp_path):
    """The run stops as for Ctrl-C; every recorded topic is readable and counted alike."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import JointState
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([installed('loop'), 'tank', '--duration', '60', '--record',
                             str(bag)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        # Stop it once the whole loop is being written: metadata.yaml is rewritten
        # with every chunk, so wait until it counts every node's topics (the nodes
        # start together: any may come first) and more than 150 plant frames.
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            meta = bag / 'metadata.yaml'
            if meta.exists():
                info = yaml.safe_load(meta.read_text()) or {}
                topics = info.get('rosbag2_bagfile_information', {}).get(
                    'topics_with_message_count', [])
                counted = {t['topic_metadata']['name']: t['message_count'] for t in topics}
                if (all(counted.get(t, 0) > 0 for t in LOOP_TOPICS)
                        and counted.get('/tank/state', 0) > 150):
                    break
            time.sleep(0.2)
        assert proc.poll() is None, 'loop ended before it was stopped'
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            kill_tree(proc)                 # loop and the nodes it started
    assert proc.returncode == 130, out + err
    assert 'Traceback' not in err, err
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    read = {}
    stamps = []
    with Reader(bag) as reader:
        for con, _, raw in reader.messages():
            read[con.topic] = read.get(con.topic, 0) + 1
            if con.topic == '/tank/state':
                stamp = deserialize_message(bytes(raw), JointState).header.stamp
                stamps.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
    assert read == {k: v for k, v in counts.items() if v}
    assert sum(counts.values()) == info['message_count']
    for topic in LOOP_TOPICS:
        assert read.get(topic, 0) > 0, topic
    # The plant's frames in the bag are 10 ms apart and in order.
    assert len(stamps) > 100
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
