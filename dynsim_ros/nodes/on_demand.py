"""
Publish a value only while someone reads it.

A ``Float64`` value topic that no subscription is matched to costs nothing
per frame: :func:`publish_value` asks the publisher for its matched
subscriptions (``get_subscription_count``, the middleware's match count,
kept up to date by its discovery threads) and builds and sends the message
only when there is one.  A subscription that appears mid-run (``ros2 topic
echo``) is matched by discovery; its first message is the next one
published after that.  ``state`` (``JointState``) and ``/diagnostics`` do
not go through here: they are always published.

A transient-local publisher (our nodes' outputs in lockstep) always sends:
its history is there for a reader that matches later (the lockstep clock
counts every message of its participants), so skipping a message before
the match would lose it for good and stall the clock.
"""

from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy
from std_msgs.msg import Float64


def publish_value(pub: Publisher, value: float) -> bool:
    """Publish ``Float64(value)`` on ``pub`` if someone reads it; return whether it was sent."""
    if (pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
            or pub.get_subscription_count() > 0):
        pub.publish(Float64(data=value))
        return True
    return False
