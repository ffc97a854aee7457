"""
The runner's side of an external controller: its setpoint, finding it, starting it.

With ``--controller external`` the runner publishes the scenario's setpoint
profile on ``setpoint`` itself (:class:`SetpointSource`, in the monitor's
context) and waits for a node that subscribes ``measurement`` and
``setpoint`` and publishes ``command`` in the scenario's namespace
(:func:`external_controllers`).  ``--controller-command`` starts the
user's command with :func:`controller_argv`.
"""

from dynsim_ros.loop.online.processes import command_argv
from dynsim_ros.nodes.lockstep import Follower, output
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.clock import to_ns
from dynsim_ros.runtime.diagnostics import CONTROLLER
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import Float64

#: Node names of the runner itself, never taken for the user's controller.
RUNNER_NODES = ('loop_monitor', 'loop_setpoint')


class SetpointSource(Node):
    """
    Publish the scenario's setpoint profile on ``setpoint`` every controller period.

    Parameters
    ----------
    scenario : dynsim_ros.loop.scenario.Scenario
        The scenario (its controller's ``setpoint_profile`` and sample time).
    context : rclpy.context.Context
        The runner's context.
    plan : dynsim_ros.loop.scenario.clocked.ClockPlan
        The clock: wall and paced publish from a timer on the node clock
        (simulated time when paced), lockstep at every controller instant
        once the external controller's command of that instant was seen.

    """

    def __init__(self, scenario, context, plan):
        overrides = [Parameter('use_sim_time', value=plan.clocked)]
        super().__init__('loop_setpoint', namespace=scenario.namespace, context=context,
                         parameter_overrides=overrides)
        self._signal = scenario.setpoint_signal
        lockstep = {'lockstep': plan.clock == 'lockstep', 'lockstep_after': plan.external_after}
        self._pub, self._delivery = output(self, topics.SETPOINT, 10, lockstep)
        period = scenario.sample_time(CONTROLLER)
        self._start = None
        #: Whether the profile runs (wall and paced: :meth:`go`, once the loop is connected).
        self.running = False
        if plan.clock == 'lockstep':
            Follower(self, lockstep, to_ns(period),
                     lambda elapsed: True, self._publish_at,
                     None if self._delivery is None else self._delivery.restart)
        else:
            self.create_timer(period, self._tick)

    def go(self):
        """Start the profile at the next timer tick (the loop is connected)."""
        self.running = True

    def _tick(self):
        """Timer: publish the profile at the time since the first tick after :meth:`go`."""
        if not self.running:
            return
        now = self.get_clock().now().nanoseconds
        if self._start is None:
            self._start = now
        self._publish_at(now - self._start)

    @property
    def publisher(self):
        """Return the ``setpoint`` publisher."""
        return self._pub

    def _publish_at(self, elapsed):
        """Publish the profile's value at ``elapsed`` [ns since the start]."""
        self._pub.publish(Float64(data=float(self._signal(elapsed * 1e-9))))
        if self._delivery is not None:
            self._delivery.sent(elapsed)


def external_controllers(node, namespace):
    """
    Return the nodes that could be the user's controller in ``namespace``.

    A candidate subscribes ``<namespace>/measurement`` and
    ``<namespace>/setpoint`` and publishes ``<namespace>/command``; the
    runner's own nodes are not candidates.  Names are fully qualified.
    """
    def names(infos):
        # Endpoints are known before their node's name is: those wait for the name.
        return {(i.node_namespace.rstrip('/') + '/' + i.node_name) for i in infos
                if i.node_name not in RUNNER_NODES and not i.node_name.startswith('_NODE_')}
    base = namespace.rstrip('/')
    return sorted(names(node.get_subscriptions_info_by_topic(f'{base}/measurement'))
                  & names(node.get_subscriptions_info_by_topic(f'{base}/setpoint'))
                  & names(node.get_publishers_info_by_topic(f'{base}/command')))


def _compatible(sub, pub):
    """Return whether a subscription endpoint's QoS matches a publisher endpoint's."""
    sub, pub = sub.qos_profile, pub.qos_profile
    return not ((sub.durability == DurabilityPolicy.TRANSIENT_LOCAL
                 and pub.durability == DurabilityPolicy.VOLATILE)
                or (sub.reliability == ReliabilityPolicy.RELIABLE
                    and pub.reliability == ReliabilityPolicy.BEST_EFFORT))


def unmatched(node, namespace, setpoint_pub):
    """
    Return what keeps the external controller from being matched ('' when it is).

    The runner can see three of the controller's connections: its
    ``setpoint`` subscription matched to the runner's publisher
    ``setpoint_pub``, the runner's own ``command`` subscriptions matched to
    its publisher, and every ``command`` subscription in the graph (the
    plant's) with a QoS that the publisher serves (a lockstep subscription
    of ours turns volatile for a volatile publisher, :mod:`dynsim_ros.nodes.lockstep`).
    """
    base = namespace.rstrip('/')
    setpoint, command = f'{base}/setpoint', f'{base}/command'
    wanted = len(node.get_subscriptions_info_by_topic(setpoint))
    if setpoint_pub.get_subscription_count() < wanted:
        return f"its subscription on {setpoint} to match the runner's publisher"
    pubs = node.get_publishers_info_by_topic(command)
    for sub in node.get_subscriptions_info_by_topic(command):
        if not all(_compatible(sub, pub) for pub in pubs):
            return (f'the subscription of {sub.node_namespace.rstrip("/")}/{sub.node_name} '
                    f"on {command} to accept its publisher's QoS")
    for sub in node.subscriptions:
        if sub.topic_name == command and sub.get_publisher_count() < len(pubs):
            return f"its publisher on {command} to match the runner's subscription"
    return ''


def controller_argv(command, scenario, clocked):
    """
    Return the argv of the user's controller command in the scenario's namespace.

    ``command`` is split as a shell would (no shell runs,
    :func:`dynsim_ros.loop.online.processes.command_argv`); the namespace and, when
    clocked, ``use_sim_time`` are added as ROS arguments.

    Raises
    ------
    ValueError
        For a command that is empty or cannot be split, or whose program
        cannot be started (not found, not executable).

    """
    argv = command_argv(command)
    argv += ['--ros-args', '-r', f'__ns:={scenario.namespace}']
    if clocked:
        argv += ['-p', 'use_sim_time:=true']
    return argv
