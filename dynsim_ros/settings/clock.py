"""
Parameters of the ``clock`` node and the lockstep parameters of the other nodes.

The clock's are :data:`CLOCK_PARAMETERS`; every node of ours that can run
in lockstep (plant, sensor, controller, signal) adds
:data:`LOCKSTEP_PARAMETERS`.  A stream is ``TOPIC:PERIOD[:OFFSET]`` in
seconds (:func:`dynsim_ros.runtime.clock.parse_stream`): one message per
instant ``OFFSET + k PERIOD`` after the clock's start.
"""

from dynsim_ros.params.spec import Param

#: Clock modes: wall-clock paced ticks, or ticks that wait for every participant.
CLOCK_MODES = ('paced', 'lockstep')

#: What the lockstep clock does about a participant that did not answer in time.
TIMEOUT_ACTIONS = ('wait', 'skip')

#: Bounds of the real-time factor.
RTF_MIN, RTF_MAX = 0.01, 1000.0

CLOCK_PARAMETERS = (
    Param('step_size', 0.01, 'simulated time between two /clock ticks', unit='s',
          minimum=1e-6, maximum=3600.0, read_only=True),
    Param('start_time', 0.0, 'simulated time of the first tick', unit='s', minimum=0.0,
          maximum=1e9, read_only=True),
    Param('mode', 'paced', 'paced: ticks at real_time_factor x wall time; lockstep: the next '
          'tick when every participant has published what is due', kind='str',
          choices=CLOCK_MODES, read_only=True),
    Param('real_time_factor', 1.0, 'simulated seconds per wall second (paced mode); a change '
          'applies from the next tick', minimum=RTF_MIN, maximum=RTF_MAX),
    Param('participants', (), 'lockstep: TOPIC:PERIOD[:OFFSET] of every participant, one '
          'message per instant OFFSET + k PERIOD after the start', kind='str_list',
          read_only=True),
    Param('lockstep_lead', 0, 'lockstep: ticks the clock may run ahead of the participants; '
          '0 for a participant that acts on the ticks themselves (an external node), more '
          'only when every participant counts its inputs (our nodes)', kind='int', minimum=0,
          maximum=10_000, read_only=True),
    Param('lockstep_timeout', 1.0, 'wall time a tick waits for a participant before it is '
          'reported', unit='s', minimum=0.001, maximum=3600.0),
    Param('lockstep_on_timeout', 'wait', 'after a timeout: keep waiting, or skip the '
          "participant's missing messages", kind='str', choices=TIMEOUT_ACTIONS),
    Param('step_frames', 1, 'ticks one ~/step call advances', kind='int', minimum=1,
          maximum=1_000_000),
    Param('start_paused', False, 'start paused: no tick until ~/pause false or ~/step',
          kind='bool', read_only=True),
    Param('diagnostics_period', 1.0, 'wall-clock period of the diagnostics', unit='s',
          minimum=0.05, maximum=60.0, read_only=True),
    Param('plants', (), 'NODE:MODEL of every plant of the run (fully qualified node name, '
          'plant model): the entities of the standard simulation services, reset by '
          '~/reset_simulation; in lockstep the state topic of each is a participant',
          kind='str_list', read_only=True),
    Param('scenario', '', 'the scenario of the run (a tag of every plant entity)', kind='str',
          read_only=True),
    Param('reset_timeout', 10.0, 'wall time a reset waits for the lockstep participants to '
          "catch up and for each plant's reset service to answer", unit='s', minimum=0.1,
          maximum=3600.0),
)

LOCKSTEP_PARAMETERS = (
    Param('lockstep', False, 'follow a lockstep /clock tick by tick: act at every own '
          'instant, using input samples by count (needs use_sim_time)', kind='bool',
          read_only=True),
    Param('lockstep_inputs', (), 'lockstep: TOPIC:PERIOD[:OFFSET] of the producer of each '
          'input topic (relative names as the node subscribes them)', kind='str_list',
          read_only=True),
    Param('lockstep_after', (), "lockstep: TOPIC:PERIOD[:OFFSET] of an external node's "
          'output; an instant is published only once its message due then was seen',
          kind='str_list', read_only=True),
)
