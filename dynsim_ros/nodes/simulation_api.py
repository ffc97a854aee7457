"""
The standard ROS 2 simulation services of the ``clock`` node (``simulation_interfaces``).

When ``simulation_interfaces`` can be imported (:data:`MISSING` is None),
the clock serves, as its own private names (``/clock/step_simulation`` ...):
``~/get_simulator_features``, ``~/get_simulation_state``,
``~/set_simulation_state``, ``~/step_simulation``, the action
``~/simulate_steps``, ``~/reset_simulation``, ``~/get_entities`` and
``~/get_entity_info``.  Every one of them calls the clock's own methods
(:class:`dynsim_ros.nodes.clock_node.ClockNode`: ``set_paused``, ``step``,
``reset``), which ``~/pause`` and ``~/step`` use too; this module only maps
the standard's requests, states and result codes onto them.  The plants of
the run (the clock's ``plants`` parameter) are the entities.  Manual:
``doc/clock.md``.
"""

from dynsim_ros.runtime import topics
from dynsim_ros.runtime.clock import PAUSED, PLAYING, select, STOPPED, transition
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.qos import QoSProfile

try:
    from simulation_interfaces.action import SimulateSteps
    from simulation_interfaces.msg import (
        EntityCategory, Result, SimulationState, SimulatorFeatures, TagsFilter)
    from simulation_interfaces.srv import (
        GetEntities, GetEntityInfo, GetSimulationState, GetSimulatorFeatures, ResetSimulation,
        SetSimulationState, StepSimulation)
except ImportError as err:
    #: Why the standard services are off (the import error), or None when they are on.
    MISSING = str(err) or type(err).__name__
else:
    MISSING = None


#: QoS of the SimulateSteps feedback: reliable, with a history as long as the longest burst
#: of ticks one callback of the clock publishes (a lockstep check: 1000).
FEEDBACK_QOS = QoSProfile(depth=1000)


def _result(code, message=''):
    """Return a ``simulation_interfaces/msg/Result``."""
    return Result(result=code, error_message=message)


class SimulationApi:
    """
    Serve the standard simulation services on a clock node.

    Parameters
    ----------
    clock : dynsim_ros.nodes.clock_node.ClockNode
        The clock; the services that wait (set state, step, reset, the
        action) run in its ``waiting_group``.

    """

    #: What works here, as the standard's feature constants (nothing else is listed).
    FEATURES = () if MISSING else (
        SimulatorFeatures.ENTITY_TAGS, SimulatorFeatures.ENTITY_CATEGORIES,
        SimulatorFeatures.ENTITY_INFO_GETTING, SimulatorFeatures.SIMULATION_RESET,
        SimulatorFeatures.SIMULATION_RESET_TIME, SimulatorFeatures.SIMULATION_RESET_STATE,
        SimulatorFeatures.SIMULATION_STATE_GETTING, SimulatorFeatures.SIMULATION_STATE_SETTING,
        SimulatorFeatures.SIMULATION_STATE_PAUSE, SimulatorFeatures.STEP_SIMULATION_SINGLE,
        SimulatorFeatures.STEP_SIMULATION_MULTIPLE, SimulatorFeatures.STEP_SIMULATION_ACTION)

    #: The standard's states of ours, both ways.
    STATES = {} if MISSING else {
        STOPPED: SimulationState.STATE_STOPPED, PLAYING: SimulationState.STATE_PLAYING,
        PAUSED: SimulationState.STATE_PAUSED}

    def __init__(self, clock):
        self.clock = clock
        group = clock.waiting_group
        services = (
            (GetSimulatorFeatures, 'get_simulator_features', self._features, None),
            (GetSimulationState, 'get_simulation_state', self._get_state, None),
            (SetSimulationState, 'set_simulation_state', self._set_state, group),
            (StepSimulation, 'step_simulation', self._step, group),
            (ResetSimulation, 'reset_simulation', self._reset, group),
            (GetEntities, 'get_entities', self._entities, None),
            (GetEntityInfo, 'get_entity_info', self._entity_info, None),
        )
        self.services = [clock.create_service(kind, f'~/{name}', callback, callback_group=g)
                         for kind, name, callback, g in services]
        self._goals = {}
        # A paused paced clock publishes a step's ticks in a burst: a feedback each,
        # kept until every reader has it (rclpy's default keeps 10).
        self.action = ActionServer(
            clock, SimulateSteps, '~/simulate_steps', self._simulate,
            goal_callback=lambda goal: GoalResponse.ACCEPT,
            cancel_callback=self._cancel, callback_group=group,
            feedback_pub_qos_profile=FEEDBACK_QOS)

    # ------------------------------------------------------------------ state

    def _features(self, request, response):
        """GetSimulatorFeatures: exactly what works."""
        response.features.features = list(self.FEATURES)
        response.features.custom_info = (
            'dynsim_ros clock: a step is one /clock tick of step_size; the entities are the '
            'plants of the run (no pose, no spawning); doc/clock.md')
        return response

    def _get_state(self, request, response):
        """GetSimulationState: stopped (paused at the start), playing or paused."""
        response.state.state = self.STATES[self.clock.state]
        response.result = _result(Result.RESULT_OK)
        return response

    async def _set_state(self, request, response):
        """SetSimulationState: play, pause, stop (pause and reset); quitting refused."""
        target = request.state.state
        names = {code: name for name, code in self.STATES.items()}
        if target == SimulationState.STATE_QUITTING:
            response.result = _result(
                Result.RESULT_FEATURE_UNSUPPORTED,
                'quitting is not supported: the clock node runs until it is stopped '
                '(Ctrl-C or SIGTERM to its process)')
            return response
        if target not in names:
            known = target in (SimulationState.STATE_NO_WORLD,
                               SimulationState.STATE_LOADING_WORLD)
            response.result = _result(
                Result.RESULT_FEATURE_UNSUPPORTED if known
                else SetSimulationState.Response.INCORRECT_TRANSITION,
                (f'state {target} (no world / loading world) is not supported: dynsim_ros '
                 'loads no worlds' if known else f'state {target} is not a SimulationState')
                + '; allowed: STOPPED (0), PLAYING (1), PAUSED (2)')
            return response
        outcome, message = transition(self.clock.state, names[target])
        if outcome == 'already':
            response.result = _result(SetSimulationState.Response.ALREADY_IN_TARGET_STATE,
                                      message)
        elif outcome == 'incorrect':
            response.result = _result(SetSimulationState.Response.INCORRECT_TRANSITION,
                                      message)
        elif names[target] == STOPPED:
            outcome, message = await self.clock.reset(paused=True)
            response.result = _result(
                Result.RESULT_OK if outcome == 'ok'
                else SetSimulationState.Response.STATE_TRANSITION_ERROR,
                '' if outcome == 'ok' else message)
        else:
            self.clock.set_paused(names[target] == PAUSED)
            response.result = _result(Result.RESULT_OK)
        return response

    # ------------------------------------------------------------------ steps

    async def _step(self, request, response):
        """StepSimulation: while paused, ``steps`` ticks; answers once they are done."""
        refused = self.clock.not_steppable()
        if refused is not None:
            response.result = _result(Result.RESULT_OPERATION_FAILED, refused)
            return response
        done = await self.clock.step(request.steps).future
        self.clock.get_logger().info(f'StepSimulation: {self.clock.describe(done)}')
        response.result = _result(Result.RESULT_OK)
        return response

    def _cancel(self, goal_handle):
        """Cancel a SimulateSteps goal: its remaining ticks are not published."""
        request = self._goals.get(bytes(goal_handle.goal_id.uuid))
        if self.clock.cancel_step(request):
            return CancelResponse.ACCEPT
        return CancelResponse.REJECT

    async def _simulate(self, goal_handle):
        """SimulateSteps: ``steps`` ticks, feedback after each one; cancellable."""
        result = SimulateSteps.Result()
        refused = self.clock.not_steppable()
        if refused is not None:
            result.result = _result(Result.RESULT_OPERATION_FAILED, refused)
            goal_handle.abort()
            return result

        def feedback(request):
            goal_handle.publish_feedback(SimulateSteps.Feedback(
                completed_steps=request.done, remaining_steps=request.remaining))
        key = bytes(goal_handle.goal_id.uuid)
        request = self.clock.step(goal_handle.request.steps, feedback)
        self._goals[key] = request
        try:
            await request.future
        finally:
            del self._goals[key]
        text = self.clock.describe(request)
        self.clock.get_logger().info(f'SimulateSteps: {text}')
        if request.cancelled:
            result.result = _result(Result.RESULT_OK, text)
            goal_handle.canceled()
        else:
            result.result = _result(Result.RESULT_OK)
            goal_handle.succeed()
        return result

    # ------------------------------------------------------------------ reset

    async def _reset(self, request, response):
        """ResetSimulation: plants (state) and/or time; other scopes refused."""
        scope = request.scope
        every = scope in (ResetSimulation.Request.SCOPE_DEFAULT, ResetSimulation.Request.SCOPE_ALL)
        ours = ResetSimulation.Request.SCOPE_TIME | ResetSimulation.Request.SCOPE_STATE
        if not every and scope & ~ours:
            response.result = _result(
                Result.RESULT_FEATURE_UNSUPPORTED,
                f'scope {scope} is not supported: nothing is spawned in dynsim_ros '
                '(SCOPE_SPAWNED); allowed: SCOPE_DEFAULT (0), SCOPE_TIME (1), SCOPE_STATE (2), '
                'both (3), SCOPE_ALL (255)')
            return response
        outcome, message = await self.clock.reset(
            time_too=every or bool(scope & ResetSimulation.Request.SCOPE_TIME),
            plants=every or bool(scope & ResetSimulation.Request.SCOPE_STATE))
        codes = {'ok': Result.RESULT_OK, 'busy': Result.RESULT_INCORRECT_STATE,
                 'failed': Result.RESULT_OPERATION_FAILED}
        response.result = _result(codes[outcome], '' if outcome == 'ok' else message)
        return response

    # --------------------------------------------------------------- entities

    def _entities(self, request, response):
        """GetEntities: the plants, by name regex, category and tags."""
        filters = request.filters
        if filters.bounds.type != filters.bounds.TYPE_EMPTY or filters.bounds.points:
            response.result = _result(Result.RESULT_FEATURE_UNSUPPORTED,
                                      'bounds filters are not supported: plants have no pose')
            return response
        mode = filters.tags.filter_mode
        if mode not in (TagsFilter.FILTER_MODE_ANY, TagsFilter.FILTER_MODE_ALL):
            response.result = _result(
                Result.RESULT_OPERATION_FAILED,
                f'tags filter_mode {mode} is not allowed: FILTER_MODE_ANY (0) or '
                'FILTER_MODE_ALL (1)')
            return response
        try:
            plants = select(self.clock.plants, filters.filter, filters.tags.tags,
                            mode == TagsFilter.FILTER_MODE_ALL)
        except ValueError as err:
            response.result = _result(Result.RESULT_OPERATION_FAILED, str(err))
            return response
        categories = {c.category for c in filters.categories}
        if categories and EntityCategory.CATEGORY_DYNAMIC_OBJECT not in categories:
            plants = []
        response.entities = [p.name for p in plants]
        response.result = _result(Result.RESULT_OK)
        return response

    def _entity_info(self, request, response):
        """GetEntityInfo: a plant's category (dynamic object), description and tags."""
        plant = next((p for p in self.clock.plants if p.name == request.entity), None)
        if plant is None:
            response.result = _result(
                Result.RESULT_NOT_FOUND,
                f"no entity '{request.entity}': the entities are "
                + (', '.join(p.name for p in self.clock.plants) or 'none (no plants)'))
            return response
        response.info.category.category = EntityCategory.CATEGORY_DYNAMIC_OBJECT
        response.info.description = (
            f"{plant.model} plant{f' of scenario {plant.scenario}' if plant.scenario else ''}: "
            f'state on {plant.resolve(topics.STATE)}, reset by {plant.resolve(topics.RESET)}')
        response.info.tags = list(plant.tags)
        response.result = _result(Result.RESULT_OK)
        return response
