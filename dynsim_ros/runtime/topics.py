"""
The topic names of the dynsim_ros nodes: the contract between their processes.

Relative names resolve in a node's namespace; a scenario remaps a plant's
input and output names onto them.  Every publisher, subscription, remap and
monitor takes the name from here.
"""

#: Plant: every frame as ``sensor_msgs/JointState`` (names, positions = states, velocities).
STATE = 'state'
#: Controller -> plant: the command (a scenario remaps the plant's command input onto it).
COMMAND = 'command'
#: Controller: the setpoint it follows (published from its profile, else subscribed).
SETPOINT = 'setpoint'
#: Sensor -> controller: the measured output.
MEASUREMENT = 'measurement'
#: Sensor: the plant value it measures (remapped onto the controlled output).
SENSOR_INPUT = 'input'
#: Signal node: its profile's value (remapped onto a plant input, the disturbance).
SIGNAL = 'signal'
#: Every node's status (absolute), see :mod:`dynsim_ros.runtime.diagnostics`.
DIAGNOSTICS = '/diagnostics'
#: Simulated time (absolute), followed with ``use_sim_time``.
CLOCK = '/clock'
#: Plant: the ``std_srvs/Trigger`` service that resets it (in its namespace, like ``state``).
RESET = 'reset'


def delivered(topic):
    """
    Return the topic on which a lockstep producer announces ``topic``'s deliveries.

    A producer of ours that feeds an external node publishes there the
    instant [s after the start] of each ``topic`` message once every reliable
    reader has acknowledged it; the lockstep clock counts this topic instead
    of ``topic`` (``doc/clock.md``).
    """
    return f'{topic}_delivered'
