"""
A test's own rclpy node in a context of its own, spun on a thread: the graph and service calls.

rclpy's signal handlers stay off, so that the probe outlives a signal a test
sends and pytest keeps its own Ctrl-C.
"""

import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


class Probe:
    """
    One node, in ``domain`` (default: the test run's) and ``namespace``.

    Subclasses add their subscriptions after ``__init__``.
    """

    def __init__(self, name, namespace=None, domain=None):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def nodes(self):
        """Return the fully qualified names of the nodes in the graph."""
        return {f"{ns.rstrip('/')}/{name}"
                for name, ns in self.node.get_node_names_and_namespaces()}

    def call(self, srv_type, name, request, timeout=30.0):
        """Call a service (waiting for it); return the response."""
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f'no service {name}'
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done():
            assert time.monotonic() < end, f'no answer from {name}'
            time.sleep(0.01)
        return future.result()

    def close(self):
        """Stop spinning, destroy the node and shut the context down."""
        self.executor.shutdown(timeout_sec=1.0)
        self.thread.join(timeout=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
