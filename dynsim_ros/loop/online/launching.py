"""
What a scenario's launch file starts, without launch_ros: the nodes and their settings.

``launch/<scenario>.launch.py`` returns :func:`launch_description` of its
scenario: the :data:`LAUNCH_ARGUMENTS` declared, and each entry of
:func:`launch_nodes` as a ``launch_ros.actions.Node``.  The recipe lives
here, so the launch files and ``loop`` start the same nodes with the same
parameters (the clock plan of :mod:`dynsim_ros.loop.scenario.clocked`).
Manual: ``doc/scenario.md`` (section "Launch files").
"""

from dynsim_ros.loop.scenario import clocked, load
from dynsim_ros.params.spec import as_lists
from dynsim_ros.runtime import topics
from dynsim_ros.runtime.diagnostics import CONTROLLER
from dynsim_ros.runtime.topics import delivered

#: The launch arguments: name, default (text, as launch passes it) and meaning.
LAUNCH_ARGUMENTS = (
    ('use_sim_time', 'false', 'true: every node follows /clock (implied by clock:=paced or '
     'lockstep; with clock:=none something else must publish /clock)'),
    ('controller', 'builtin', "builtin: the scenario's controller node; external: none, a "
     'node of yours subscribes measurement and setpoint and publishes command in the '
     "scenario's namespace (a setpoint node publishes the scenario's setpoint profile)"),
    ('clock', 'none', 'none: the system clock; paced or lockstep: start the clock node '
     '(doc/clock.md) and run every node on its time'),
    ('real_time_factor', '1.0', 'simulated seconds per wall second of a paced clock '
     '(clock:=paced only)'),
    ('params_file', '', "extra ROS 2 parameters file applied after the scenario's own "
     '(empty: none)'),
)

#: Values of the ``clock`` launch argument (``none`` is ``loop --clock wall``).
LAUNCH_CLOCKS = ('none',) + tuple(c for c in clocked.CLOCKS if c != 'wall')

#: Values of the ``controller`` launch argument.
LAUNCH_CONTROLLERS = clocked.CONTROLLERS

#: Node name of the setpoint publisher that replaces our controller's profile.
SETPOINT_NODE = 'setpoint'

_TRUE, _FALSE = ('true', '1', 'yes', 'on'), ('false', '0', 'no', 'off', '')


def _flag(name, value):
    """Return a launch argument's text as a bool, or raise a ValueError naming it."""
    text = str(value).strip().lower()
    if text in _TRUE or text in _FALSE:
        return text in _TRUE
    raise ValueError(f'launch argument {name}:={value!r} is not allowed: true or false')


def _choice(name, value, choices):
    """Return ``value`` if it is one of ``choices``, else raise a ValueError naming it."""
    if value not in choices:
        raise ValueError(f'launch argument {name}:={value!r} is not allowed: one of '
                         f"{', '.join(choices)}")
    return value


def _rate(value):
    """Return the real-time factor's text as a float > 0, or raise a ValueError."""
    try:
        rate = float(value)
    except (TypeError, ValueError):
        rate = float('nan')
    if not rate > 0.0 or rate == float('inf'):
        raise ValueError(f'launch argument real_time_factor:={value!r} is not allowed: a '
                         'number > 0')
    return rate


def paused_launch(clock, controller):
    """
    Return whether a launch starts the clock paused: lockstep with an external controller.

    Our lockstep subscriptions of an external node's topic are made volatile
    when its (volatile) publisher is discovered, so a command it published
    before that could be lost; the ``loop`` runner waits for the graph to
    settle before it unpauses the clock, a launch leaves that to the user.
    """
    return clock == 'lockstep' and controller == 'external'


def launch_nodes(scenario_name, use_sim_time='false', controller='builtin', clock='none',
                 real_time_factor='1.0', params_file=''):
    """
    Return the keyword arguments of each ``launch_ros.actions.Node`` of a scenario.

    Parameters
    ----------
    scenario_name : str
        A shipped scenario's name or the path of a scenario file.
    use_sim_time, controller, clock, real_time_factor, params_file : str
        The launch arguments (:data:`LAUNCH_ARGUMENTS`), as text.

    Returns
    -------
    list of dict
        ``package``, ``executable``, ``name``, ``namespace``, ``parameters``
        (files and dicts, applied in order), ``remappings``, ``output``: the
        clock node first when clocked, then the scenario's nodes as ``loop``
        starts them, and the setpoint node with an external controller.

    Raises
    ------
    ValueError
        For an argument that is not allowed, or a scenario that cannot be used.

    """
    sim_time = _flag('use_sim_time', use_sim_time)
    controller = _choice('controller', controller, LAUNCH_CONTROLLERS)
    clock = _choice('clock', clock, LAUNCH_CLOCKS)
    rate = _rate(real_time_factor)
    if rate != 1.0 and clock != 'paced':
        # It would change nothing: say so rather than run at another pace than asked.
        raise ValueError(f'launch argument real_time_factor:={real_time_factor!r} is not '
                         f'allowed with clock:={clock}: it paces clock:=paced only (lockstep '
                         'runs as fast as its slowest node, none on the system clock)')
    scenario = load(scenario_name, [params_file] if params_file else ())
    node_params, nodes = {}, []
    external = controller == 'external'
    plan = None
    if clock != 'none':
        plan = clocked.plan(scenario, clock=clock, real_time_factor=rate,
                            controller=controller)
        node_params = plan.node_params
        # No runner unpauses it: a clock with our nodes only runs at once (a lockstep one
        # waits for its participants by itself); one with an external controller in
        # lockstep starts paused until the user unpauses it (doc/scenario.md).
        paused = paused_launch(clock, controller)
        params = as_lists(dict(plan.clock_params, start_paused=paused))
        nodes.append(_node(clocked.CLOCK_NODE, clocked.CLOCK_NODE, '', [params]))
    for launch in scenario.nodes():
        if launch.role == CONTROLLER and external:
            continue
        extra = dict(node_params.get(launch.role, {}))
        if sim_time:
            extra['use_sim_time'] = True
        parameters = list(scenario.files) + ([as_lists(extra)] if extra else [])
        nodes.append(_node(launch.executable, launch.name, scenario.namespace, parameters,
                           launch.remaps))
    if external:
        values = {'profile': scenario.setpoint_profile,
                  'sample_time': scenario.sample_time(CONTROLLER)}
        if plan is not None and plan.clocked:
            values['use_sim_time'] = True
        if plan is not None and plan.clock == 'lockstep':
            values.update(lockstep=True, lockstep_after=list(plan.external_after))
        if sim_time:
            values['use_sim_time'] = True
        remaps = [(topics.SIGNAL, topics.SETPOINT)]
        if plan is not None and plan.external_after:
            remaps.append((delivered(topics.SIGNAL), delivered(topics.SETPOINT)))
        nodes.append(_node('signal', SETPOINT_NODE, scenario.namespace, [values], remaps))
    return nodes


def _node(executable, name, namespace, parameters, remaps=()):
    """Return one node's ``launch_ros.actions.Node`` keyword arguments."""
    return {'package': 'dynsim_ros', 'executable': executable, 'name': name,
            'namespace': namespace or '/', 'parameters': parameters,
            'remappings': [tuple(r) for r in remaps], 'output': 'screen'}


def launch_description(scenario_name):
    """
    Return the ``launch.LaunchDescription`` of a scenario's launch file.

    It declares :data:`LAUNCH_ARGUMENTS` and, once launch knows their
    values, starts a ``launch_ros.actions.Node`` for each entry of
    :func:`launch_nodes`.  launch and launch_ros are imported here, not at
    the top, so that the rest of this module runs without them.
    """
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    def nodes(context):
        values = {arg: LaunchConfiguration(arg).perform(context)
                  for arg, _, _ in LAUNCH_ARGUMENTS}
        return [Node(**kwargs) for kwargs in launch_nodes(scenario_name, **values)]

    return LaunchDescription(
        [DeclareLaunchArgument(arg, default_value=default, description=meaning)
         for arg, default, meaning in LAUNCH_ARGUMENTS]
        + [OpaqueFunction(function=nodes)])
