"""
A plain rclpy node that prints the parameters rcl gave it, as one JSON line.

Run as ``python3 param_probe.py --ros-args ...`` (``ros2 launch`` adds the
``--params-file`` arguments of its ``parameters``).  It prints ``PROBE``
and a JSON object: ``node`` (its fully qualified name), ``files`` (the text
of every ``--params-file``, in order) and ``overrides`` (each parameter rcl
parsed for it: ``[TYPE, value]``, TYPE a ``rclpy.Parameter.Type`` name,
``NOT_SET`` for an empty list), then exits 0.
"""

import json
import sys

import rclpy
from rclpy.node import Node


def main():
    """Print what rcl parsed for this node and exit."""
    args = sys.argv[1:]
    files = [args[i + 1] for i, arg in enumerate(args[:-1]) if arg == '--params-file']
    texts = []
    for path in files:
        with open(path, encoding='utf-8') as stream:
            texts.append(stream.read())
    rclpy.init()
    node = Node('param_probe')
    overrides = {}
    for name, param in node._parameter_overrides.items():
        value = param.value
        if value is not None and not isinstance(value, (bool, int, float, str)):
            value = list(value)
        overrides[name] = [param.type_.name, value]
    print('PROBE ' + json.dumps({'node': node.get_fully_qualified_name(), 'files': texts,
                                 'overrides': overrides}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
