"""The clock's pacing and lockstep arithmetic, without ROS (runtime/clock.py)."""

from types import SimpleNamespace

from dynsim_ros.loop.scenario import clocked
from dynsim_ros.loop.scenario import load_scenario, SCENARIO_NAMES
from dynsim_ros.runtime.clock import (
    check_plants, CountedInput, Lockstep, Pacer, parse_plants, parse_stream, parse_streams,
    PAUSED, Plant, PLAYING, select, stamp_ns, state_of, StepRequest, Steps, STOPPED, Stream,
    TickQueue, to_ns, transition)
from dynsim_ros.runtime.topics import STATE
import pytest

MS = 1_000_000


def test_stream_parse_and_counts():
    s = parse_stream('/aircraft_pitch/command:0.02:0.02')
    assert s == Stream('/aircraft_pitch/command', 20 * MS, 20 * MS)
    assert s.spec == '/aircraft_pitch/command:0.02:0.02'
    # instants 20, 40, 60 ms after the start
    assert [s.due(t * MS) for t in (0, 19, 20, 39, 40, 60)] == [0, 0, 1, 1, 2, 3]
    assert [s.before(t * MS) for t in (0, 20, 21, 40, 41)] == [0, 0, 1, 1, 2]
    assert s.is_due(40 * MS) and not s.is_due(30 * MS) and not s.is_due(0)
    assert parse_stream('state:0.01') == Stream('state', 10 * MS, 0)


@pytest.mark.parametrize('text', ['command', 'command:0', 'command:-1', 'command:x',
                                  'command:0.1:-0.1', '9bad:0.1', 'a:0.1:0:1', 'a:nan'])
def test_stream_parse_refuses(text):
    with pytest.raises(ValueError, match=r"parameter 'participants' entry .*TOPIC:PERIOD"):
        parse_stream(text)


def test_streams_refuse_a_topic_twice():
    with pytest.raises(ValueError, match="'a' more than once"):
        parse_streams(['a:0.1', 'a:0.2'])


def test_pacer_deadlines_and_rate_change_without_jump():
    p = Pacer(10 * MS, 1.0)
    p.start(0, 1_000 * MS)
    assert p.deadline(0) == 1_000 * MS and p.deadline(5) == 1_050 * MS
    # From tick 5 on at rate 2: tick 5 keeps its deadline, then 5 ms per tick.
    p.set_rate(2.0, 5)
    assert p.deadline(5) == 1_050 * MS
    assert p.deadline(7) == 1_060 * MS
    p.set_rate(0.5, 7)
    assert p.deadline(7) == 1_060 * MS and p.deadline(8) == 1_080 * MS
    assert p.interval() == 20 * MS
    with pytest.raises(ValueError, match='real_time_factor'):
        p.set_rate(0.0, 8)


def test_lockstep_owed_waits_timeouts_skip():
    book = Lockstep([Stream('state', 10 * MS), Stream('command', 20 * MS, 20 * MS)], 10 * MS)
    assert book.owed(0) == {'state': 1}
    book.received('state')
    assert book.complete(0)
    assert book.owed(1) == {'state': 1}
    book.received('state')
    assert book.owed(2) == {'state': 1, 'command': 1}
    book.received('state')
    book.note_wait(book.owed(2))
    book.timed_out(book.owed(2))
    assert book.waits == {'state': 0, 'command': 1}
    assert book.timeouts == {'state': 0, 'command': 1}
    book.skip(book.owed(2))
    assert book.complete(2)
    # A skipped message is not owed again; the next one is.
    book.received('state')
    assert book.owed(4) == {'state': 1, 'command': 1}
    book.restart()
    assert book.owed(0) == {'state': 1}


def test_counted_input_uses_samples_made_before():
    cmd = CountedInput(Stream('command', 20 * MS))
    assert cmd.needed_before(0) == 0           # nothing made before the start
    assert cmd.needed_before(20 * MS) == 1     # the sample of instant 0
    assert cmd.needed_before(30 * MS) == 2     # instants 0 and 20 ms
    assert cmd.add(1.5) == 0 and cmd.add(2.5) == 20 * MS
    assert cmd.ready(2) and not cmd.ready(3)


def test_tick_queue_due_in_order_and_restart():
    q = TickQueue(20 * MS)
    assert not q.clock(5_000 * MS)            # the start: instant 0 is due
    assert q.pending() == 0
    q.finish()
    q.clock(5_010 * MS)
    assert q.pending() is None
    q.clock(5_050 * MS)                       # instants 20 and 40 ms
    assert q.pending() == 20 * MS
    q.finish()
    assert q.pending() == 40 * MS
    assert q.clock(0)                         # restarted from 0
    assert q.restarts == 1 and q.pending() == 0 and q.start == 0


def test_to_ns_rounds():
    assert to_ns(0.01) == 10 * MS and to_ns(0.1 + 0.2) == 300 * MS


def test_steps_run_in_order_and_finish_once_complete():
    steps, ticks = Steps(), []
    first = steps.add(StepRequest(2, on_tick=lambda r: ticks.append((r.done, r.remaining))))
    second = steps.add(StepRequest(1))
    assert steps.wanted == 3 and steps.active
    assert steps.add(StepRequest(0)).finished, 'no ticks: done at once'
    for tick in (7, 8, 9):
        steps.published(tick)
    assert ticks == [(1, 1), (2, 0)]
    assert (first.first, first.last, second.first, second.last) == (7, 8, 9, 9)
    assert steps.wanted == 0
    assert steps.settle(lambda tick: tick <= 8) == [first]
    assert first.finished and not second.finished
    assert steps.settle(lambda tick: True) == [second] and not steps.active


def test_a_cancelled_step_publishes_no_more_and_a_wait_finishes_when_complete():
    steps = Steps()
    long = steps.add(StepRequest(1000))
    steps.published(0)
    assert steps.cancel(long) and long.cancelled and long.finished
    assert steps.wanted == 0 and not steps.cancel(long)
    wait = steps.wait(0)
    assert steps.wanted == 0 and steps.active
    assert steps.settle(lambda tick: False) == [] and steps.settle(lambda t: True) == [wait]


def test_simulation_states_and_transitions():
    assert (state_of(True, 0), state_of(True, 3), state_of(False, 0)) == \
        (STOPPED, PAUSED, PLAYING)
    assert transition(STOPPED, PAUSED)[0] == 'incorrect'
    assert transition(PAUSED, PAUSED) == ('already', 'already paused')
    for current, target in ((STOPPED, PLAYING), (PLAYING, PAUSED), (PAUSED, STOPPED),
                            (PLAYING, STOPPED), (PAUSED, PLAYING)):
        assert transition(current, target)[0] == 'ok'


def test_plants_parse_resolve_and_tags():
    plant, = parse_plants(['/tank/tank:tank'], 'tank')
    assert plant == Plant('/tank/tank', 'tank', 'tank')
    assert plant.resolve('state') == '/tank/state' and plant.spec == '/tank/tank:tank'
    assert plant.tags == ('model:tank', 'scenario:tank')
    assert Plant('/x', 'lti').resolve('reset') == '/reset' and Plant('/x', 'lti').tags == \
        ('model:lti',)
    for bad in ('tank', '/tank/tank', 'tank:tank', '/tank/tank:', '/t/t:a:b'):
        with pytest.raises(ValueError, match=f"parameter 'plants' entry '{bad}'"):
            parse_plants([bad])
    with pytest.raises(ValueError, match="'/a/a' more than once"):
        parse_plants(['/a/a:tank', '/a/a:lti'])


def test_plants_and_participants_must_agree():
    plants = parse_plants(['/a/a:tank'])
    check_plants(plants, parse_streams(['/a/state:0.01', '/a/command:0.02']), 'state')
    check_plants([], parse_streams(['/b/state:0.01']), 'state')
    # A plant that is not counted (an external controller's loop) is still a plant.
    check_plants(plants, parse_streams(['/a/measurement_delivered:0.02']), 'state')
    with pytest.raises(ValueError, match="'/b/state' is a plant's state but no plant"):
        check_plants(plants, parse_streams(['/a/state:0.01', '/b/state:0.01']), 'state')


def test_select_by_regex_and_tags():
    plants = parse_plants(['/tank/tank:tank', '/pitch/aircraft:aircraft_pitch'], 'demo')
    names = [p.name for p in plants]
    assert [p.name for p in select(plants)] == names
    assert [p.name for p in select(plants, 'tank')] == ['/tank/tank']
    assert [p.name for p in select(plants, '^tank')] == []
    assert [p.name for p in select(plants, '', ['model:tank', 'model:x'])] == ['/tank/tank']
    assert select(plants, '', ['model:tank', 'model:x'], match_all=True) == []
    assert [p.name for p in select(plants, '', ['model:tank', 'scenario:demo'],
                                   match_all=True)] == ['/tank/tank']
    with pytest.raises(ValueError, match="filter '\\(' is not a regular expression"):
        select(plants, '(')


@pytest.mark.parametrize('name', SCENARIO_NAMES)
def test_every_scenario_gives_the_clock_its_plant_agreeing_with_the_participants(name):
    scenario = load_scenario(name)
    for clock, controller in (('paced', 'builtin'), ('lockstep', 'builtin'),
                              ('lockstep', 'external')):
        params = clocked.plan(scenario, clock=clock, controller=controller).clock_params
        plant = next(node for node in scenario.nodes() if node.role == 'plant')
        assert params['plants'] == (f'{scenario.fqn(plant.name)}:{scenario.plant}',)
        assert params['scenario'] == name
        if clock == 'lockstep':
            check_plants(parse_plants(params['plants']), parse_streams(params['participants']),
                         STATE)
    assert not clocked.plan(scenario, clock='wall').clock_params


# --- edges of each promise, by hand ------------------------------------------------------


def test_a_stamp_is_its_seconds_and_nanoseconds_in_ns():
    assert stamp_ns(SimpleNamespace(sec=2, nanosec=5)) == 2_000_000_005


def test_instants_strictly_before_and_on_the_grid_with_an_offset():
    """Period 10 ns, offset 3 ns: the instants 3, 13, 23, ..."""
    s = Stream('t', 10, 3)
    assert [s.before(t) for t in (3, 4, 13, 14)] == [0, 1, 1, 2]
    assert s.is_due(3) and s.is_due(13) and not s.is_due(10) and not s.is_due(2)
    assert Stream('t', 10).before(11) == 2                              # instants 0 and 10


def test_stream_parse_message_and_edges():
    """An offset of 0 is allowed; a period that rounds to 0 ns is not, 1 ns is."""
    with pytest.raises(ValueError) as err:
        parse_stream('command')
    assert str(err.value) == (
        "parameter 'participants' entry 'command' is not allowed: TOPIC:PERIOD[:OFFSET], a "
        'ROS topic name, a period > 0 and an offset >= 0 in seconds (e.g. /tank/command:0.1)')
    assert parse_stream('a:0.1:0') == Stream('a', 100 * MS, 0)
    assert parse_stream('a:1e-9') == Stream('a', 1, 0)
    with pytest.raises(ValueError, match="entry 'a:1e-10' is not allowed"):
        parse_stream('a:1e-10')


def test_streams_name_their_parameter():
    with pytest.raises(ValueError, match="^parameter 'participants' entry 'x' is not allowed"):
        parse_streams(['x'])
    with pytest.raises(ValueError, match="^parameter 'inputs' entry 'x' is not allowed"):
        parse_streams(['x'], name='inputs')


def test_pacer_defaults_and_edges():
    """Rate 1 by default, no anchor until start; a step of 1 ns, at least 1 ns between ticks."""
    p = Pacer(1)
    assert p.rate == 1.0 and p.anchor is None and p.interval() == 1
    p.set_rate(4.0, 5)                                   # before start: only the rate
    assert p.rate == 4.0 and p.anchor is None
    assert p.interval() == 1                             # round(1 / 4) = 0: still 1 ns
    with pytest.raises(ValueError, match=r'^step = 0 ns is not allowed: > 0$'):
        Pacer(0)


def test_lockstep_counts_add_up():
    book = Lockstep([Stream('a', 10)], 10)
    for _ in range(2):
        book.note_wait({'a': 1})
        book.timed_out({'a': 1})
    book.skip({'a': 2})
    book.skip({'a': 1})
    assert (book.waits, book.timeouts, book.credit) == ({'a': 2}, {'a': 2}, {'a': 3})


def test_a_counted_input_keeps_its_values_in_order():
    counted = CountedInput(Stream('a', 10, 5))
    assert (counted.add(1.5), counted.add(2.5)) == (5, 15)
    assert counted.values == [1.5, 2.5]


def test_tick_queue_offset_same_reading_and_counts():
    """Period 10, offset 3: due from 3 on; a reading repeated is no restart."""
    queue = TickQueue(10, 3)
    assert queue.clock(0) is False and queue.pending() is None
    assert queue.clock(0) is False and queue.clock(3) is False
    assert queue.pending() == 3 and queue.restarts == 0
    queue.clock(23)                                      # instants 3, 13, 23
    done = []
    for _ in range(2):
        done.append(queue.pending())
        queue.finish()
    assert done == [3, 13] and queue.done == 2
    queue.clock(33)                                      # 33 joins after 23
    assert [queue.pending(), queue.finish(), queue.pending(), queue.finish(),
            queue.pending()] == [23, None, 33, None, None]
    for now in (5, 1):                                   # back twice
        assert queue.clock(now) is True
    assert queue.restarts == 2


def test_step_request_starts_with_nothing_published():
    request = StepRequest(3)
    assert (request.first, request.last, request.cancelled, request.finished) == \
        (None, None, False, False)


def test_a_wait_is_a_request_of_no_ticks_on_its_tick():
    steps = Steps()
    wait = steps.wait(4)
    assert (wait.count, wait.finished, wait.last) == (0, False, 4)
    seen = []
    assert steps.settle(lambda tick: seen.append(tick) or tick >= 5) == []
    assert seen == [4]
    other = steps.wait(6)
    assert steps.cancel(other) and other.finished and other.cancelled is False


def test_cancel_says_whether_ticks_were_left():
    """All ticks out (not yet complete): not cancelled, finished; one tick left: cancelled."""
    steps = Steps()
    out = steps.add(StepRequest(1))
    left = steps.add(StepRequest(2))
    for tick in (0, 1):
        steps.published(tick)
    assert left.remaining == 1
    assert steps.cancel(out) and (out.cancelled, out.finished) == (False, True)
    assert steps.cancel(left) and (left.cancelled, left.finished) == (True, True)
    assert not steps.active


def test_transition_messages():
    assert transition(STOPPED, PAUSED) == (
        'incorrect', 'stopped -> paused is not a transition: a stopped simulation is paused '
                     'at its start already; play it or step it')
    assert transition(STOPPED, PLAYING) == ('ok', 'stopped -> playing')


def test_plants_without_a_scenario_and_a_namespace_ending_in_x():
    plant, = parse_plants(['/robotX/tank:tank'])
    assert plant.scenario == '' and plant.tags == ('model:tank',)
    assert plant.resolve('state') == '/robotX/state'
    with pytest.raises(ValueError) as err:
        parse_plants(['tank'])
    assert str(err.value) == (
        "parameter 'plants' entry 'tank' is not allowed: NODE:MODEL, the plant node's fully "
        'qualified name and its plant model (e.g. /tank/tank:tank)')
    with pytest.raises(ValueError, match="but no plant of 'plants' publishes it$"):
        check_plants([plant], [Stream('/b/state', 10)], 'state')
