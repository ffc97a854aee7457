"""
The clock's standard simulation services (simulation_interfaces) over real DDS.

Every service and the SimulateSteps action is called from a separate process
(``sim_api_client.py``); every result code the clock gives is checked, and 100
StepSimulation steps of a lockstep loop give the ``loop --offline`` trace.
"""

import json
import pathlib
import selectors
import subprocess
import sys
import time

from conftest import installed
from dynsim_ros.loop import offline
from dynsim_ros.loop.judging import verdict
from dynsim_ros.loop.online.monitor import MonitorThread
from dynsim_ros.loop.online.processes import command_line, NodeProcess
from dynsim_ros.loop.scenario import clocked, load_scenario, NodeLaunch
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from test_clock_node import MS, ns, Observer, start, stop

pytestmark = [pytest.mark.ros, pytest.mark.ros_tools('simulation_interfaces')]

HERE = pathlib.Path(__file__).resolve().parent

#: What the clock must list in GetSimulatorFeatures, by the standard's names: nothing else.
FEATURES = ('ENTITY_TAGS', 'ENTITY_CATEGORIES', 'ENTITY_INFO_GETTING', 'SIMULATION_RESET',
            'SIMULATION_RESET_TIME', 'SIMULATION_RESET_STATE', 'SIMULATION_STATE_GETTING',
            'SIMULATION_STATE_SETTING', 'SIMULATION_STATE_PAUSE', 'STEP_SIMULATION_SINGLE',
            'STEP_SIMULATION_MULTIPLE', 'STEP_SIMULATION_ACTION')


class Client:
    """The client process: one JSON request per line, one JSON answer per line."""

    def __init__(self, spin):
        self.spin = spin
        self.proc = subprocess.Popen([sys.executable, str(HERE / 'sim_api_client.py')],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.selector = selectors.DefaultSelector()
        self.selector.register(self.proc.stdout, selectors.EVENT_READ)
        assert self._answer(60.0) == {'ready': True}

    def _answer(self, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.selector.select(timeout=0.01):
                line = self.proc.stdout.readline()
                if not line:
                    raise AssertionError(f'the client exited ({self.proc.wait()})')
                try:
                    return json.loads(line)
                except ValueError:
                    continue      # a log line of the client
            self.spin(0.0)
        raise AssertionError('no answer from the client')

    def ask(self, timeout=60.0, **request):
        self.proc.stdin.write(json.dumps(request) + '\n')
        return self._answer(timeout)

    def call(self, srv, timeout=60.0, **req):
        """Return ``(result code, error message, response)`` of a service call."""
        response = self.ask(timeout, op='call', srv=srv, req=req)['response']
        result = response.get('result', {})
        return result.get('result'), result.get('error_message'), response

    def close(self):
        self.proc.stdin.close()
        try:
            self.proc.wait(10.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def codes():
    """Return the standard's constants (imported here: the mark skips without them)."""
    from simulation_interfaces.msg import Result, SimulationState, SimulatorFeatures
    from simulation_interfaces.srv import SetSimulationState
    return Result, SimulationState, SimulatorFeatures, SetSimulationState.Response


@pytest.fixture
def observer():
    obs = Observer()
    yield obs
    obs.close()


def _spin(observer):
    return lambda seconds: observer.executor.spin_once(timeout_sec=seconds)


def test_paced_clock_serves_every_service_and_the_action(observer):
    Result, State, Features, Set = codes()
    levels = []
    observer.node.create_subscription(
        JointState, '/clk/state', lambda m: levels.append((ns(m.header.stamp), m.position[0])),
        1000)
    clock = start('clock', '-p', 'start_paused:=true', '-p', 'start_time:=1.0',
                  '-p', "plants:=['/clk/tank:tank']", '-p', 'scenario:=demo')
    plant = start('tank_plant', '-r', '__ns:=/clk', '-p', 'use_sim_time:=true',
                  '-p', 'initial_level:=0.05')
    client = Client(_spin(observer))
    ticks = observer.ticks

    def count_ticks():
        return len(ticks)

    def quiet():
        assert observer.spin_until_quiet(count_ticks, 0.5, 20.0)
        return [t for _, t in ticks]

    def set_state(state):
        return client.call('SetSimulationState', state={'state': state})[:2]

    def state():
        code, _, response = client.call('GetSimulationState')
        assert code == Result.RESULT_OK
        return response['state']['state']

    try:
        code, _, response = client.call('GetSimulatorFeatures')
        assert sorted(response['features']['features']) == sorted(
            getattr(Features, name) for name in FEATURES)
        assert state() == State.STATE_STOPPED
        assert set_state(State.STATE_PAUSED)[0] == Set.INCORRECT_TRANSITION
        assert set_state(State.STATE_STOPPED)[0] == Set.ALREADY_IN_TARGET_STATE
        code, text = set_state(State.STATE_QUITTING)
        assert code == Result.RESULT_FEATURE_UNSUPPORTED and 'quitting' in text
        assert set_state(State.STATE_NO_WORLD)[0] == Result.RESULT_FEATURE_UNSUPPORTED
        assert set_state(9)[0] == Set.INCORRECT_TRANSITION
        assert ticks == [], 'nothing stepped yet'

        # The plant anchors at the first tick it reads; inflow makes its level rise.
        observer.spin_until(lambda: observer.inflow.get_subscription_count() > 0
                            and observer.node.count_subscribers('/clock') >= 2, 20.0,
                            'the plant')
        observer.inflow.publish(Float64(data=0.001))
        observer.spin_for(0.5)
        assert client.call('StepSimulation', steps=5)[0] == Result.RESULT_OK
        assert quiet() == [1000 * MS + k * 10 * MS for k in range(5)]
        assert state() == State.STATE_PAUSED
        assert client.call('StepSimulation', steps=0)[0] == Result.RESULT_OK
        assert set_state(State.STATE_PAUSED)[0] == Set.ALREADY_IN_TARGET_STATE
        assert len(quiet()) == 5

        # Playing: stepping is refused, by the service and by the action.
        assert set_state(State.STATE_PLAYING)[0] == Result.RESULT_OK
        assert state() == State.STATE_PLAYING
        code, text, _ = client.call('StepSimulation', steps=3)
        assert code == Result.RESULT_OPERATION_FAILED and 'not paused' in text
        goal = client.ask(op='goal', steps=3)
        assert goal['status'] == 6 and goal['feedback'] == []        # ABORTED
        assert goal['result']['result']['result'] == Result.RESULT_OPERATION_FAILED
        assert set_state(State.STATE_PAUSED)[0] == Result.RESULT_OK
        before = len(quiet())

        # SimulateSteps: a feedback per tick, then the result.
        goal = client.ask(op='goal', steps=20)
        assert goal['status'] == 4, goal                               # SUCCEEDED
        assert goal['result']['result']['result'] == Result.RESULT_OK
        assert goal['feedback'] == [[k, 20 - k] for k in range(1, 21)]
        assert len(quiet()) == before + 20

        # A long one, cancelled; a reset while it runs is refused.
        before = len(ticks)
        goal = client.ask(op='goal', steps=100_000, cancel_after=3,
                          during={'srv': 'ResetSimulation', 'req': {}})
        assert goal['status'] == 5, goal                               # CANCELED
        assert goal['during']['result']['result'] == Result.RESULT_INCORRECT_STATE
        assert 'step is in progress' in goal['during']['result']['error_message']
        text = goal['result']['result']['error_message']
        done = int(text.split('stepped ')[1].split(' ')[0])
        assert 'cancelled' in text and 3 <= done < 100_000
        assert len(quiet()) == before + done
        completed = [c for c, _ in goal['feedback']]
        assert completed == list(range(1, len(completed) + 1))

        # Scopes that cannot be honoured.
        for scope in (4, 8, 6):
            code, text, _ = client.call('ResetSimulation', scope=scope)
            assert code == Result.RESULT_FEATURE_UNSUPPORTED and f'scope {scope}' in text

        # SCOPE_STATE: the plant back to its initial level, the time goes on.
        initial = levels[0][1]
        assert initial == pytest.approx(0.05) and levels[-1][1] > initial
        last_tick = ticks[-1][1]
        seen = len(levels)
        assert client.call('ResetSimulation', scope=2)[0] == Result.RESULT_OK
        observer.spin_until(lambda: len(levels) > seen, 10.0, 'the reset frame')
        assert levels[seen][1] == initial
        assert state() == State.STATE_PAUSED
        assert client.call('StepSimulation', steps=1)[0] == Result.RESULT_OK
        assert quiet()[-1] == last_tick + 10 * MS

        # SCOPE_TIME: back to start_time (stopped: paused at the start).
        assert client.call('ResetSimulation', scope=1)[0] == Result.RESULT_OK
        assert state() == State.STATE_STOPPED
        assert client.call('StepSimulation', steps=2)[0] == Result.RESULT_OK
        assert quiet()[-2:] == [1000 * MS, 1010 * MS]

        # SCOPE_DEFAULT while playing: plants and time reset, still playing.
        assert set_state(State.STATE_PLAYING)[0] == Result.RESULT_OK
        observer.spin_for(0.5)
        seen = len(levels)
        assert client.call('ResetSimulation')[0] == Result.RESULT_OK
        assert state() == State.STATE_PLAYING
        observer.spin_until(lambda: any(lv == initial for _, lv in levels[seen:]), 10.0,
                            'the plant reset')
        mark = len(ticks)
        observer.spin_for(0.3)
        assert ticks[mark][1] < 1500 * MS, 'the ticks start again from start_time'

        # STOPPED from playing: paused and reset to the start.
        assert set_state(State.STATE_STOPPED)[0] == Result.RESULT_OK
        assert state() == State.STATE_STOPPED
        quiet()
        assert client.call('StepSimulation', steps=1)[0] == Result.RESULT_OK
        assert quiet()[-1] == 1000 * MS

        # Entities: the plant, by regex, tags and category.
        def entities(**filters):
            code, text, response = client.call('GetEntities', filters=filters)
            return code, text, response.get('entities')
        assert entities() == (Result.RESULT_OK, '', ['/clk/tank'])
        assert entities(filter='^/clk/')[2] == ['/clk/tank']
        assert entities(filter='other')[2] == []
        assert entities(filter='(')[0] == Result.RESULT_OPERATION_FAILED
        assert entities(tags={'tags': ['model:tank']})[2] == ['/clk/tank']
        assert entities(tags={'tags': ['model:tank', 'scenario:other']})[2] == ['/clk/tank']
        assert entities(tags={'tags': ['model:tank', 'scenario:other'],
                              'filter_mode': 1})[2] == []
        assert entities(tags={'tags': ['model:tank', 'scenario:demo'],
                              'filter_mode': 1})[2] == ['/clk/tank']
        assert entities(tags={'tags': ['x'], 'filter_mode': 7})[0] == \
            Result.RESULT_OPERATION_FAILED
        assert entities(categories=[{'category': 4}])[2] == ['/clk/tank']
        assert entities(categories=[{'category': 1}])[2] == []
        assert entities(bounds={'type': 3, 'points': [{}, {'x': 1.0}]})[0] == \
            Result.RESULT_FEATURE_UNSUPPORTED
        code, _, response = client.call('GetEntityInfo', entity='/clk/tank')
        assert code == Result.RESULT_OK
        assert response['info']['category']['category'] == 4      # CATEGORY_DYNAMIC_OBJECT
        assert response['info']['tags'] == ['model:tank', 'scenario:demo']
        code, text, _ = client.call('GetEntityInfo', entity='/nope')
        assert code == Result.RESULT_NOT_FOUND and '/clk/tank' in text
    finally:
        client.close()
        status_p, out_p = stop(plant)
        status_c, out_c = stop(clock)
    assert status_c == 0 and status_p == 0, out_c + out_p
    assert 'Traceback' not in out_c


def test_a_reset_no_plant_answers_fails_with_the_standard_codes(observer):
    Result, State, _, Set = codes()
    clock = start('clock', '-p', "plants:=['/ghost/ghost:tank']", '-p', 'reset_timeout:=0.5')
    client = Client(_spin(observer))
    try:
        code, text, _ = client.call('ResetSimulation')
        assert code == Result.RESULT_OPERATION_FAILED
        assert 'no answer from the reset service of /ghost/ghost within 0.5 s' in text
        code, text, _ = client.call('SetSimulationState', state={'state': State.STATE_STOPPED})
        assert code == Set.STATE_TRANSITION_ERROR and '/ghost/ghost' in text
        code, _, response = client.call('GetSimulationState')
        assert response['state']['state'] == State.STATE_PLAYING, 'left as it was'
    finally:
        client.close()
        status, out = stop(clock)
    assert status == 0, out


def test_without_the_package_the_clock_runs_and_says_why(observer):
    script = ('import sys\nsys.modules["simulation_interfaces"] = None\n'
              'from dynsim_ros.nodes.clock_node import main\nsys.exit(main())\n')
    proc = subprocess.Popen([sys.executable, '-c', script, '--ros-args', '-p',
                             'start_paused:=true'], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        names = {}

        def services():
            names.update(observer.node.get_service_names_and_types())
            return '/clock/pause' in names
        observer.spin_until(services, 20.0, 'the clock services')
        observer.spin_for(1.0)
        names.update(observer.node.get_service_names_and_types())
    finally:
        status, out = stop(proc, timeout=30.0)
    assert status == 0, out
    assert '/clock/step' in names and '/clock/step_simulation' not in names
    lines = [ln for ln in out.splitlines() if 'standard simulation services' in ln]
    assert len(lines) == 1 and 'are off: simulation_interfaces cannot be imported' in lines[0]


@pytest.mark.parametrize('args, text', [
    (['-p', "plants:=['tank']"], "parameter 'plants' entry 'tank' is not allowed: NODE:MODEL"),
    (['-p', 'mode:=lockstep', '-p', "participants:=['/a/state:0.01', '/b/state:0.01']",
      '-p', "plants:=['/b/b:tank']"], "parameter 'participants' entry '/a/state' is a "
                                      "plant's state but no plant"),
])
def test_plants_that_disagree_with_the_participants_are_refused(args, text):
    proc = subprocess.Popen([installed('clock'), '--ros-args', *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    status, out = proc.wait(20.0), proc.stdout.read()
    assert status == 2 and out.startswith(f'clock: error: {text}'), out
    assert len(out.strip().splitlines()) == 1


def test_100_lockstep_step_simulation_steps_give_the_offline_trace(tmp_path):
    Result, State, _, _ = codes()
    profile = tmp_path / 'early_step.yaml'
    profile.write_text('/aircraft_pitch/controller:\n  ros__parameters:\n'
                       "    setpoint_profile: 'step:0.0,0.2,0.3'\n")
    scenario = load_scenario('aircraft_pitch', [str(profile)], duration=1.0)
    plan = clocked.plan(scenario, clock='lockstep')
    (tmp_path / 'clock.yaml').write_text(plan.clock_yaml())
    (tmp_path / 'nodes.yaml').write_text(plan.params_yaml(scenario))
    spinner = MonitorThread(scenario, time.time_ns(), sim_time=True, lockstep=True)
    clock = NodeLaunch('clock', clocked.CLOCK_NODE, clocked.CLOCK_NODE)
    procs = [NodeProcess(clock, [installed('clock'), '--ros-args', '--params-file',
                                 str(tmp_path / 'clock.yaml')], tmp_path)]
    for launch in scenario.nodes():
        procs.append(NodeProcess(launch, command_line(scenario, launch)
                                 + ['--params-file', str(tmp_path / 'nodes.yaml')], tmp_path))
    records = spinner.monitor.records
    client = None
    try:
        client = Client(lambda seconds: time.sleep(0.001))
        assert client.call('GetSimulationState')[2]['state']['state'] == State.STATE_STOPPED
        code, _, _ = client.call('StepSimulation', timeout=120.0, steps=100)
        assert code == Result.RESULT_OK
        # Answered once every participant has published what is due by tick 99.
        deadline = time.monotonic() + 20.0
        want = {'state': 100, 'measurement': 50, 'command': 50, 'setpoint': 50}
        while any(len(records[k]) < n for k, n in want.items()):
            assert time.monotonic() < deadline, {k: len(records[k]) for k in want}
            time.sleep(0.05)
        trace = verdict.judge(scenario, records, 0.0, None, plan=plan)[0]
        goal = client.ask(op='goal', steps=10)
        assert goal['status'] == 4 and goal['feedback'][-1] == [10, 0]
        # STOPPED in lockstep: the participants catch up, the plant resets, time goes back.
        seen = len(records['state'])
        code, text, _ = client.call('SetSimulationState', state={'state': State.STATE_STOPPED})
        assert code == Result.RESULT_OK, text
        assert client.call('StepSimulation', steps=1)[0] == Result.RESULT_OK
        deadline = time.monotonic() + 20.0
        while len(records['state']) <= seen:
            assert time.monotonic() < deadline, 'no plant frame after the reset'
            time.sleep(0.05)
        restarted = records['state'][seen]
    finally:
        if client is not None:
            client.close()
        exits = [p.stop() for p in reversed(procs)]
        spinner.shutdown()
    assert exits == [0] * len(procs), [p.output_tail() for p in procs]
    assert len(trace.output.t) == 100 and trace.output.t[-1] == pytest.approx(0.99)
    reference = offline.run(scenario, transport='sample')
    for name in ('output', 'setpoint', 'measurement', 'command'):
        online_, offline_ = getattr(trace, name), getattr(reference, name)
        keep = offline_.t <= 0.99 + 1e-9
        assert online_.t.size == int(keep.sum()) >= 50, name
        assert np.max(np.abs(online_.t - offline_.t[keep])) <= 1e-9, name
        assert np.max(np.abs(online_.v - offline_.v[keep])) <= 1e-9, name
    assert np.ptp(trace.command.v) > 0.05, 'the step is in the 100 ticks'
    assert restarted[0] == 0.0 and restarted[1] == reference.output.v[0]
