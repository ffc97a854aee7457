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
"""

from rclpy.publisher import Publisher
from std_msgs.msg import Float64


def publish_value(pub: Publisher, value: float) -> bool:
    """Publish ``Float64(value)`` on ``pub`` if someone reads it; return whether it was sent."""
    if pub.get_subscription_count() > 0:
        pub.publish(Float64(data=value))
        return True
    return False
