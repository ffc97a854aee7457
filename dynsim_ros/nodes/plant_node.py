"""
The plant node: one model in real time on the node's clock, a ROS adapter of its core.

:class:`PlantNode` maps its parameters (:mod:`dynsim_ros.settings.plant`) onto a
:class:`dynsim_ros.cores.plant.PlantCore`, input messages onto samples, the timer,
``/clock`` and lockstep ticks onto frames, and the frames onto ``state``
(``JointState``), the value topics and ``/diagnostics``; ``main_<plant>`` (one per
registered plant) are the console scripts.  Manual: ``doc/plant.md``.
"""

from dynsim_ros.cores.plant import LOCKSTEP_NAMES, plant_setup, PlantCore
from dynsim_ros.models import model_class, MODELS
from dynsim_ros.nodes.common import (
    apply_bare_key_files, given_parameters, ParameterBinding, refuse_unknown_overrides, run_node,
    StartupError, throttled_log)
from dynsim_ros.nodes.diagnostics import StatusPublisher
from dynsim_ros.nodes.lockstep import Follower, lockstep_inputs, publisher, subscription
from dynsim_ros.nodes.on_demand import publish_value
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import PLANT
from dynsim_ros.settings.clock import LOCKSTEP_PARAMETERS
from dynsim_ros.settings.plant import all_parameters, fault_parameters
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

#: History depth of the state and value publishers: a burst of catch-up frames (a late
#: wake-up, a /clock step of many frames) reaches a subscriber with a deep enough queue.
FRAME_QUEUE = 1000


def _from_core(name, doc):
    """Return a read-only property that is the core's attribute ``name``."""
    return property(lambda self: getattr(self._core, name), doc=doc)


class PlantNode(Node):
    """
    Step one plant model in real time and publish its states and outputs.

    The behaviour is the :class:`dynsim_ros.cores.plant.PlantCore`'s; the
    node maps parameters, messages, timers and ``/clock`` onto it.

    Parameters
    ----------
    plant : str
        A name of :data:`dynsim_ros.models.MODELS`.
    node_name : str, optional
        Default: ``plant``.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``namespace``, ``context``,
        ``parameter_overrides``, ``cli_args``, ...).

    Raises
    ------
    dynsim_ros.nodes.common.StartupError
        For a parameter value that is not allowed or an unknown parameter.

    """

    def __init__(self, plant, node_name=None, **kwargs):
        try:
            model_class(plant)
        except ValueError as err:
            raise StartupError(str(err)) from None
        super().__init__(node_name or plant, **kwargs)
        self._core = None
        apply_bare_key_files(self, kwargs.get('cli_args'),
                             kwargs.get('use_global_arguments', True))
        values = self._declare(plant)
        self._make_interfaces(values)
        self._follower = self._timer = self._wake = self._jump_handle = None
        if values['lockstep']:
            # An input without a stream has no producer in the loop: it keeps its
            # failsafe value (a sample someone sends counts by arrival).
            self._counted = lockstep_inputs(self, values, self.input_names, every=False)
            self._follower = Follower(self, values, self._core.period, self._lockstep_ready,
                                      self._lockstep_frame, self._lockstep_restart)
        else:
            self._make_timers()
        self._diag_timer = self.create_timer(
            values['diagnostics_period'], lambda: self._status_pub.publish(*self.health()),
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._core.announce()

    def _declare(self, plant):
        """Declare the parameters, build the core from them; return the values."""
        # The values given decide the parameters of some plants (an fmu's
        # come from the file its fmu_path names).
        given = {name: value for name, value in given_parameters(self).items()
                 if name not in LOCKSTEP_NAMES}
        self._params = ParameterBinding(
            self, all_parameters(plant, given) + LOCKSTEP_PARAMETERS,
            check=lambda v: plant_setup(plant, v, self._core and self._core.names),
            on_change=lambda changed: self._core.change(self._params.values, changed))
        values = self._params.values
        core = self._core = PlantCore(plant_setup(plant, values), values, throttled_log(self))
        faults = self._fault_params = ParameterBinding(
            self, fault_parameters(core.simulation.model), check=core.actuators.check,
            on_change=lambda changed: core.configure_faults(faults.values, self._now()))
        refuse_unknown_overrides(self, f'the {plant} plant node')
        core.configure_faults(faults.values, self._now())
        return values

    def _make_timers(self):
        """Create the frame timer and, under a simulated clock, the wake-up on each jump."""
        self._timer = self.create_timer(self._core.step_size, self._tick)
        self._timer.timer_period_ns = self._core.period
        self._core.on_rephase = self._timer.reset
        # A simulated clock wakes the node on every /clock message: a guard condition
        # triggered by the clock's jump callback runs exactly each step's frames in the
        # executor.  In real time the clock never jumps: no guard condition, so the node
        # also runs on executors without them (plant_host's events executor); alone it
        # stays on the single-threaded one, where a flood of input messages does not
        # delay its frame timer into a slip (test_reliability_flood).
        if self.get_parameter('use_sim_time').value:
            self._wake = self.create_guard_condition(self._tick)
            self._jump_handle = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1),
                              min_backward=Duration(nanoseconds=-1), on_clock_change=True),
                post_callback=lambda jump: self._wake.trigger())

    def _make_interfaces(self, values):
        """Create the publishers, the input subscriptions and the services."""
        core, lockstep = self._core, values['lockstep']
        self._state_pub = publisher(self, JointState, topics.STATE, FRAME_QUEUE, lockstep)
        self._value_pubs = {name: publisher(self, Float64, name, FRAME_QUEUE, lockstep)
                            for name in core.value_topics}
        self._status_pub = StatusPublisher(self, PLANT)
        self._subs = [subscription(
            self, Float64, name, lambda msg, name=name: self._on_input(name, msg), 10,
            lockstep) for name in core.input_names]
        self._reset_srv = self.create_service(Trigger, topics.RESET, self._on_reset)
        self._pause_srv = self.create_service(SetBool, 'pause', self._on_pause)

    @property
    def wakes_on_clock(self):
        """Whether a guard condition wakes the node on each /clock message (use_sim_time)."""
        return self._wake is not None

    def destroy_node(self):
        """Stop listening to clock jumps, then destroy the node."""
        handle, self._jump_handle = getattr(self, '_jump_handle', None), None
        if handle is not None:
            handle.unregister()
        return super().destroy_node()

    # ------------------------------------------------------- the core, read only

    core = property(lambda self: self._core, doc="The node's PlantCore.")
    inputs = _from_core('inputs', 'The InputStream of the inputs (read only).')
    input_names = _from_core('input_names', 'The input names (the input topics).')
    state_names = _from_core('state_names', 'The state names.')
    output_names = _from_core('output_names', 'The output names.')
    value_topics = _from_core('value_topics', 'The Float64 state and output topics.')
    simulation = _from_core('simulation', 'The Simulation (read it only).')
    frame = _from_core('frame', 'The index of the next frame to publish.')

    def health(self):
        """Return ``(level, message, values)``: the current diagnostics, ROS-free."""
        return self._core.health(self._now())

    # ------------------------------------------------------------ clock, inputs

    def _now(self):
        """Return the node clock's reading [ns]."""
        return self.get_clock().now().nanoseconds

    def _on_input(self, name, msg):
        """Input subscription: offer the sample to the core."""
        if self._follower is not None and name in self._counted:
            # Lockstep: the sample belongs to its producer's instant, by count; it is
            # in force just after that instant (so a frame at it still has the old one).
            instant = self._counted[name].add(msg.data)
            self._core.offer(name, msg.data, (self._follower.start or 0) + instant + 1,
                             ordered=False)
            self._follower.run()
        else:
            self._core.offer(name, msg.data, self._now())

    def _tick(self):
        """Timer / clock wake-up: run every frame due now."""
        if self._follower is None:
            self._publish(self._core.wake(self._now(), self.get_clock().ros_time_is_active))

    def _lockstep_ready(self, elapsed):
        """Return whether frame ``elapsed`` [ns after the first tick] has its inputs."""
        last = elapsed + self._core.sample_reach
        return all(c.ready(c.needed_before(last)) for c in self._counted.values())

    def _lockstep_frame(self, elapsed):
        """Lockstep: publish the frame at ``elapsed`` [ns after the start], compute the next."""
        self._publish(self._core.step(self._follower.start + elapsed))

    def _lockstep_restart(self):
        """Lockstep: the clock went back; frames and input counts start again there."""
        self._core.clock_restart(self._follower.start)
        for counted in self._counted.values():
            counted.restart()

    def _publish(self, frames):
        """Publish each frame's value topics, then its state."""
        for frame in frames:
            for name, value in frame.values.items():
                # A value topic nobody reads costs nothing (``state`` always goes out).
                publish_value(self._value_pubs[name], value)
            msg = JointState(name=list(frame.names), position=frame.position,
                             velocity=frame.velocity)
            msg.header.stamp = Time(nanoseconds=frame.stamp).to_msg()
            # Last, so that a state message means the whole frame is out (lockstep counts it).
            self._state_pub.publish(msg)

    # ---------------------------------------------------------------- services

    def _on_reset(self, request, response):
        """Reset service: initial state, histories cleared, time re-anchored."""
        response.success, response.message = True, self._core.reset()
        self._tick()
        return response

    def _on_pause(self, request, response):
        """Pause service: true freezes the simulated time, false resumes without catch-up."""
        response.success = True
        response.message = self._core.set_paused(request.data, self._now())
        self._tick()
        return response


def _entry_point(plant):
    """Return the console-script function ``main_<plant>`` of ``plant``."""
    def main(args=None):
        return run_node(lambda: PlantNode(plant), args)
    main.__name__ = main.__qualname__ = f'main_{plant}'
    main.__doc__ = f'Run the ``{plant}`` plant node; return the exit status.'
    return main


# One ``main_<plant>`` per registered plant: the console scripts ``<plant>_plant``.
globals().update({f'main_{plant}': _entry_point(plant) for plant in MODELS})

__all__ = ['PlantNode'] + [f'main_{plant}' for plant in MODELS]
