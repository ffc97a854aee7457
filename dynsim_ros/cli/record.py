"""
``record``: record topics into a rosbag2 bag in MCAP storage until stopped.

Usage::

    record -o DIR [--namespace NS] [TOPIC ...]

SIGINT or SIGTERM finishes the bag (exit 0); a bad argument is one
``record: error:`` line and exit status 2.  Manual: ``doc/recording.md``.
"""

import sys

from dynsim_ros.cli.common import OneLineParser
from dynsim_ros.nodes import stop as stop_signals
from dynsim_ros.optional import MissingLibrary, require
from dynsim_ros.recording.runinfo import software

PROG = 'record'


def build_parser():
    """Return the argument parser of ``record``."""
    p = OneLineParser(
        prog=PROG, description='Record ROS 2 topics into a rosbag2 bag in MCAP storage '
        '(a directory with metadata.yaml and one .mcap file) until SIGINT or SIGTERM.',
        epilog='Exit status: 0 after SIGINT/SIGTERM with the bag finished, 2 for a bad '
        'argument (one error line).')
    p.add_argument('-o', '--output', required=True, metavar='DIR',
                   help='bag directory to create (must not exist, or be empty)')
    p.add_argument('--namespace', metavar='NS',
                   help='record every topic under NS (and resolve relative TOPICs in it)')
    p.add_argument('topics', nargs='*', metavar='TOPIC', help='topics to record')
    return p


def _check_name(kind, name):
    """Return an error text for a malformed topic or namespace name, or ''."""
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.exceptions import InvalidTopicNameException
    full = name if name.startswith('/') else '/' + name
    try:
        validate_full_topic_name(full.rstrip('/') or '/')
    except InvalidTopicNameException:
        return (f"{kind} '{name}' is not a valid ROS name (letters, digits, '_' and '/', "
                'no leading digit in a part)')
    return ''


def main(argv=None):
    """Run ``record``; return the exit status."""
    p = build_parser()
    args = p.parse_args(argv)
    if args.namespace is not None:
        if not args.namespace.startswith('/'):
            args.namespace = '/' + args.namespace
        error = _check_name('--namespace', args.namespace) if args.namespace != '/' else ''
        if error:
            p.error(error)
        if args.namespace == '/':
            args.namespace = None
    for topic in args.topics:
        error = _check_name('TOPIC', topic)
        if error:
            p.error(error)
    try:
        require('mcap', PROG)
    except MissingLibrary as err:
        p.error(str(err))
    from dynsim_ros.recording.bag import BagError, BagWriter
    try:
        writer = BagWriter(args.output)
    except BagError as err:
        p.error(str(err))
    with stop_signals.handling() as stop:
        return _record(args, argv, writer, stop)


def _record(args, argv, writer, stop):
    """Record until a stop signal (:mod:`dynsim_ros.nodes.stop`); return the status."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from dynsim_ros.nodes.common import shutdown, STOP_LATENCY
    from dynsim_ros.nodes.recorder import Recorder
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        recorder = Recorder(writer, args.topics, args.namespace, context=context)
        writer.add_metadata('dynsim_record', dict(
            software(), argv=' '.join(sys.argv[1:] if argv is None else argv),
            namespace=args.namespace or '', topics=' '.join(args.topics)))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(recorder)
        print(f'{PROG}: recording into {writer.path} (SIGINT or SIGTERM stops)',
              file=sys.stderr, flush=True)
        while not stop.requested:
            executor.spin_once(timeout_sec=STOP_LATENCY)
        stop.ignore()
        executor.shutdown(timeout_sec=1.0)
        recorder.destroy_node()
    finally:
        stop.ignore()
        writer.close()
        shutdown(context)
    counts = writer.counts()
    print(f'{PROG}: {sum(counts.values())} messages on {len(counts)} topics in '
          f'{writer.directory}', file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
