"""
rosbag2 bags in MCAP storage: write one, read one back (ROS-free).

:class:`BagWriter` writes a bag directory (``metadata.yaml`` version 9 and
one ``.mcap`` file, as ``ros2 bag record -s mcap`` does) from serialised
messages, in chunks flushed at least every :data:`FLUSH_PERIOD`;
:func:`read_bag` reads one back, a truncated file up to its last chunk.
Manual: ``doc/recording.md``.
"""

from dataclasses import dataclass
import os
import pathlib
import struct
import time

from dynsim_ros.recording.msgdefs import message_definition, type_hash
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer
import yaml

#: rosbag2 ``metadata.yaml`` format version written (ROS 2 Jazzy's).
BAG_VERSION = 9
#: The storage identifier rosbag2 uses for MCAP.
STORAGE_ID = 'mcap'
#: Largest chunk before it is closed [bytes].
CHUNK_SIZE = 256 * 1024
#: Longest time a received message waits in memory before its chunk goes to the file [s].
FLUSH_PERIOD = 1.0


class BagError(ValueError):
    """A bag that cannot be written or read; the message says why."""


def check_new_directory(directory):
    """
    Check that a bag can be created at ``directory`` (absent, or an empty directory).

    Raises
    ------
    BagError
        When it exists and is not an empty directory.

    """
    path = pathlib.Path(directory)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise BagError(f"output '{directory}' already exists and is not an empty "
                       'directory; choose a new one')


def qos_dict(reliability='reliable', durability='volatile', depth=1000, history='keep_last'):
    """Return one offered QoS profile in the form of rosbag2's ``metadata.yaml``."""
    infinite = {'sec': 9223372036, 'nsec': 854775807}
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': dict(infinite), 'lifespan': dict(infinite),
            'liveliness': 'automatic', 'liveliness_lease_duration': dict(infinite),
            'avoid_ros_namespace_conventions': False}


def _yaml(data):
    """Return data as block-style YAML text."""
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


@dataclass
class _Topic:
    """One recorded topic."""

    name: str
    type_name: str
    channel: int
    qos: list
    type_hash: str
    count: int = 0


class BagWriter:
    """
    Write a rosbag2 bag in MCAP storage (see the module docstring).

    Parameters
    ----------
    directory : str or pathlib.Path
        The bag directory; it must not exist yet, or be empty.
    chunk_size : int, optional
        Chunk size [bytes].
    flush_period : float, optional
        Longest time between chunk flushes [s].

    Raises
    ------
    BagError
        When the directory exists and is not empty, or cannot be created.

    """

    def __init__(self, directory, chunk_size=CHUNK_SIZE, flush_period=FLUSH_PERIOD):
        self.directory = pathlib.Path(directory)
        check_new_directory(directory)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BagError(f"cannot create the bag directory '{directory}': "
                           f'{err.strerror}') from None
        name = self.directory.resolve().name or 'bag'
        self.path = self.directory / f'{name}_0.mcap'
        # Writer.flush() flushes this stream too: a flushed chunk is in the file.
        self._file = open(self.path, 'wb')
        self._writer = Writer(self._file, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile=Profile.ROS2, library='dynsim_ros recording')
        self._schemas = {}
        self._topics = {}
        self.flush_period = flush_period
        self._last_flush = time.monotonic()
        self._start = None
        self._end = None
        self.closed = False
        self._write_metadata_yaml()

    @property
    def topics(self):
        """Return ``{topic: message type}`` of the topics added so far."""
        return {t.name: t.type_name for t in self._topics.values()}

    def counts(self):
        """Return ``{topic: messages written}``."""
        return {t.name: t.count for t in self._topics.values()}

    def add_topic(self, name, type_name, qos=None):
        """
        Add a topic (once); messages of it can then be written.

        Parameters
        ----------
        name : str
            Fully qualified topic name.
        type_name : str
            ``pkg/msg/Name``.
        qos : list of dict, optional
            The publishers' offered QoS profiles (:func:`qos_dict` form).

        Raises
        ------
        dynsim_ros.recording.msgdefs.DefinitionError
            When the type's ``.msg`` file is not installed.

        """
        if name in self._topics:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SchemaEncoding.ROS2,
                data=message_definition(type_name).encode())
        qos = list(qos) if qos else [qos_dict()]
        digest = type_hash(type_name)
        channel = self._writer.register_channel(
            topic=name, message_encoding=MessageEncoding.CDR,
            schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': _yaml(qos).rstrip('\n'),
                      'topic_type_hash': digest})
        self._topics[name] = _Topic(name, type_name, channel, qos, digest)

    def write(self, topic, data, log_time, publish_time=None):
        """
        Write one serialised message of an added topic.

        Parameters
        ----------
        topic : str
            The topic (see :meth:`add_topic`).
        data : bytes
            The CDR bytes as received.
        log_time, publish_time : int
            Reception and send time [ns since the epoch]; ``publish_time``
            defaults to ``log_time``.

        """
        entry = self._topics[topic]
        publish_time = log_time if not publish_time else publish_time
        self._writer.add_message(entry.channel, log_time=int(log_time), data=bytes(data),
                                 publish_time=int(publish_time), sequence=entry.count)
        entry.count += 1
        self._start = log_time if self._start is None else min(self._start, log_time)
        self._end = log_time if self._end is None else max(self._end, log_time)
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self):
        """Close the chunk in progress, write it to the file and update ``metadata.yaml``."""
        self._writer.flush()
        self._last_flush = time.monotonic()
        self._write_metadata_yaml()

    def add_metadata(self, name, values):
        """Write an MCAP metadata record ``name`` of ``{str: str}``."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def bag_information(self):
        """Return the ``rosbag2_bagfile_information`` mapping of the bag so far."""
        start = self._start or 0
        duration = (self._end - self._start) if self._start is not None else 0
        total = sum(t.count for t in self._topics.values())
        return {
            'version': BAG_VERSION,
            'storage_identifier': STORAGE_ID,
            'duration': {'nanoseconds': int(duration)},
            'starting_time': {'nanoseconds_since_epoch': int(start)},
            'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.type_name,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': t.qos,
                                    'type_description_hash': t.type_hash},
                 'message_count': t.count}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.path.name],
            'files': [{'path': self.path.name,
                       'starting_time': {'nanoseconds_since_epoch': int(start)},
                       'duration': {'nanoseconds': int(duration)},
                       'message_count': total}],
            'custom_data': None,
            'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
        }

    def _write_metadata_yaml(self):
        """Write ``metadata.yaml`` atomically (a new file renamed over the old one)."""
        text = _yaml({'rosbag2_bagfile_information': self.bag_information()})
        tmp = self.directory / 'metadata.yaml.tmp'
        tmp.write_text(text)
        os.replace(tmp, self.directory / 'metadata.yaml')

    def close(self):
        """Finish the file (summary and index) and write the final ``metadata.yaml``."""
        if self.closed:
            return
        self.closed = True
        info = self.bag_information()
        self._writer.add_metadata('rosbag2', {'serialized_metadata': _yaml(info).rstrip()})
        self._writer.finish()
        self._file.close()
        self._write_metadata_yaml()


@dataclass
class BagMessage:
    """
    One message read from a bag.

    Attributes
    ----------
    topic, type_name : str
        Topic and message type, ``pkg/msg/Name``.
    log_time, publish_time : int
        Reception and send time [ns].
    data : bytes
        The CDR bytes.

    """

    topic: str
    type_name: str
    log_time: int
    publish_time: int
    data: bytes


def mcap_path(path):
    """
    Return the ``.mcap`` file of a bag directory (or the file itself).

    Raises
    ------
    BagError
        When there is no bag there.

    """
    path = pathlib.Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagError(f"no bag at '{path}' (not a directory or .mcap file)")
    meta = path / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            files = list(info.get('relative_file_paths') or [])
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            raise BagError(f"'{meta}' is not a rosbag2 metadata.yaml: {err}") from None
        if info.get('storage_identifier') != STORAGE_ID:
            raise BagError(f"the bag '{path}' is in '{info.get('storage_identifier')}' "
                           'storage; only mcap is read')
        if len(files) != 1:
            raise BagError(f"the bag '{path}' has {len(files)} files; one is read")
        return path / files[0]
    found = sorted(path.glob('*.mcap'))
    if len(found) != 1:
        raise BagError(f"'{path}' has no metadata.yaml and {len(found)} .mcap files "
                       '(one is read)')
    return found[0]


def read_bag(path):
    """
    Read every message and metadata record of a bag, in log-time order.

    Reads a finished file through its summary and index; a file without
    them (the writer was killed) is read as a stream up to the last
    complete record.

    Parameters
    ----------
    path : str or pathlib.Path
        A bag directory or its ``.mcap`` file.

    Returns
    -------
    messages : list of BagMessage
    metadata : dict
        ``{record name: {key: value}}``.
    complete : bool
        False when the file had to be read as a truncated stream.

    Raises
    ------
    BagError
        When the file is missing or not MCAP.

    """
    file = mcap_path(path)
    try:
        with open(file, 'rb') as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is not None:
                messages = [BagMessage(channel.topic, schema.name if schema else '',
                                       msg.log_time, msg.publish_time, msg.data)
                            for schema, channel, msg in reader.iter_messages(log_time_order=True)]
                metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
                return messages, metadata, True
    except FileNotFoundError:
        raise BagError(f"no file '{file}'") from None
    except (McapError, ValueError, EOFError, OSError):
        pass
    return _read_stream(file)


def _read_stream(file):
    """Read a (possibly truncated) MCAP file record by record up to where it breaks."""
    from mcap.records import Channel, Message, Metadata, Schema
    schemas, channels, messages, metadata = {}, {}, [], {}
    try:
        with open(file, 'rb') as stream:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    channel = channels[record.channel_id]
                    schema = schemas.get(channel.schema_id)
                    messages.append(BagMessage(channel.topic, schema.name if schema else '',
                                               record.log_time, record.publish_time,
                                               record.data))
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
    except (McapError, ValueError, EOFError, OSError, struct.error) as err:
        if not messages and not channels:
            raise BagError(f"'{file}' is not a readable MCAP file: {err}") from None
    messages.sort(key=lambda m: m.log_time)
    return messages, metadata, False
