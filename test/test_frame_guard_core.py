"""
The frame guard (dynsim_ros.runtime.frame_guard) on ``lti`` frames written out by hand.

ROS-free.  Every number is a power of two, so each frame is exact: a gain
``B = 2**1000`` times an input of ``2**-1000`` is 1, times ``2**40`` it
overflows (the ranges allow up to ``2**50``).  With ``A = 0`` explicit Euler
is ``x1 = x0 + h B u(0)`` and the midpoint method ``x1 = x0 + h B u(1/2)``.
"""

import math
import warnings

from dynsim_ros.models.lti import LTI
from dynsim_ros.numerics.integrators import make_integrator
from dynsim_ros.numerics.policies import make_policy
from dynsim_ros.numerics.simulation import Simulation
from dynsim_ros.runtime.frame_guard import advance_guarded, all_finite, outputs_guarded
from dynsim_ros.runtime.input_stream import InputStream
import numpy as np
import pytest

BIG = 2.0 ** 1000
TINY = 2.0 ** -1000
HUGE_INPUT = 2.0 ** 40
H = 0.5
H_NS = 500_000_000
LIMITS = [2.0 ** 50, 2.0 ** 50]


def simulation(method='euler', policy='hold', **matrices):
    """Return a one-state ``lti`` simulation of frames of ``H`` and its input stream."""
    model = LTI(**matrices)
    sim = Simulation(model, make_integrator(method), make_policy(policy), H)
    ranges = [model.input_range(name) for name in model.input_names]
    return sim, InputStream(model.input_names, ranges)


def quietly(call, *args, **kwargs):
    """Return ``call(*args, **kwargs)`` with every warning an error (the guard says none)."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        return call(*args, **kwargs)


# --- all_finite --------------------------------------------------------------------------


def test_all_finite_reads_every_value_of_every_array():
    assert all_finite() is True
    assert all_finite(np.array([1.0, -2.0]), [3.0], 4.0, np.zeros((2, 2))) is True
    assert all_finite(np.array([[1.0, 2.0], [3.0, math.nan]])) is False
    assert all_finite(np.zeros(2), [1.0, math.inf]) is False           # a list: np.ravel
    assert all_finite(np.zeros(2), np.array([-math.inf])) is False     # the second array
    assert all_finite(np.float64(math.nan)) is False                   # not an ndarray


# --- advance_guarded ---------------------------------------------------------------------


def two_inputs():
    """``x' = 2**1000 u + w`` (Euler, hold), ``x(0) = 0``, inputs ``u`` and ``w``."""
    return simulation(a=[0.0], b=[BIG, 1.0], c=[1.0], input_names=['u', 'w'],
                      max_inputs=LIMITS)


def test_a_finite_frame_is_taken_as_it_is():
    sim, stream = two_inputs()
    stream.offer('u', TINY, 0)
    stream.offer('w', 1.0, 0)
    ok, refused = quietly(advance_guarded, sim, stream, 0, H_NS, np.zeros(2))
    assert ok is True and refused == []
    assert sim.n == 1 and sim.x[0] == 1.0              # 0 + 0.5 (2**1000 2**-1000 + 1)
    assert stream.rejected == {'u': 0, 'w': 0}


def test_the_sample_that_overflows_is_refused_and_the_frame_runs_with_the_good_one():
    """
    Frame 1 from ``u = 2**-1000``, ``w = 1``: x = 1.  Then ``u = 2**40`` and ``w = 1`` again.

    Frame 2 overflows; only ``u`` differs from the good inputs, so only it is
    refused, and the frame runs again from frame 1's state: x = 1 + 0.5 * 2 = 2.
    A sample that arrives after the frame's sample time stays.
    """
    sim, stream = two_inputs()
    stream.offer('u', TINY, 0)
    stream.offer('w', 1.0, 0)
    assert advance_guarded(sim, stream, 0, H_NS, np.zeros(2)) == (True, [])
    good = stream.sample(0)
    stream.offer('u', HUGE_INPUT, H_NS // 2)
    stream.offer('w', 1.0, H_NS // 2)                    # the same value: not refused
    stream.offer('u', 0.25, H_NS + 1)                    # after frame 2's start: stays
    ok, refused = quietly(advance_guarded, sim, stream, H_NS, H_NS, good)
    assert ok is True and refused == [('u', HUGE_INPUT)]
    assert sim.n == 2 and sim.x[0] == 2.0
    assert stream.rejected == {'u': 1, 'w': 0} and stream.accepted == {'u': 2, 'w': 2}
    assert list(stream.sample(H_NS)) == [TINY, 1.0]
    assert list(stream.sample(H_NS + 1)) == [0.25, 1.0]


def test_every_differing_sample_is_refused_in_the_inputs_order():
    sim, stream = two_inputs()
    stream.offer('w', 3.0, 0)
    stream.offer('u', HUGE_INPUT, 0)
    ok, refused = quietly(advance_guarded, sim, stream, 0, H_NS, np.zeros(2))
    assert ok is True and refused == [('u', HUGE_INPUT), ('w', 3.0)]
    assert sim.n == 1 and sim.x[0] == 0.0              # the good inputs are zeros
    assert list(stream.sample(0)) == [0.0, 0.0]


def test_every_sample_time_of_the_frame_is_checked_through_the_actuators():
    """
    Midpoint with subframe inputs: the samples at ``t0`` and ``t0 + h/2``.

    ``u`` is ``2**-1000`` at the start and ``2**40`` by mid-frame; the
    actuators double what they get.  The frame overflows; the sample in force
    at ``t0 + h/2`` is refused (the received value, not the doubled one), a
    later one stays, and the frame runs again: x = 0.5 * 2**1000 * 2 * 2**-1000.
    """
    sim, stream = simulation('rk2_midpoint', 'subframe', a=[0.0], b=[BIG], c=[1.0],
                             max_inputs=LIMITS[:1])
    t0 = 10 * H_NS
    stream.offer('u', TINY, t0 - 1)
    stream.offer('u', HUGE_INPUT, t0 + H_NS // 4)
    stream.offer('u', 2.0 * TINY, t0 + 3 * H_NS // 4)  # after the frame's last sample time
    calls = []

    def actuators(u, t):
        """Record what the model would get, and double it."""
        calls.append((t, list(u)))
        return 2.0 * u
    ok, refused = quietly(advance_guarded, sim, stream, t0, H_NS, np.array([TINY]), actuators)
    assert ok is True and refused == [('u', HUGE_INPUT)]
    assert sim.n == 1 and sim.x[0] == 1.0
    mid = t0 + H_NS // 2
    assert calls == [(t0, [TINY]), (mid, [HUGE_INPUT]), (t0, [TINY]), (mid, [TINY])]
    assert stream.sample(mid)[0] == TINY and stream.sample(t0 + H_NS)[0] == 2.0 * TINY
    assert stream.rejected['u'] == 1


def test_a_sample_refused_at_the_frame_start_is_reported_though_mid_frame_is_good_then():
    """
    ``u = 2**40`` in force from before the frame: both sample times see it.

    Refused at ``t0`` (up to the frame's last sample time, ``t0 + h/2``), it
    is the good value at ``t0 + h/2``: one refusal, and the frame runs again:
    x = 0.5 * 2**1000 * 2**-1000 = 0.5.
    """
    sim, stream = simulation('rk2_midpoint', 'subframe', a=[0.0], b=[BIG], c=[1.0],
                             max_inputs=LIMITS[:1])
    stream.offer('u', HUGE_INPUT, 0)
    ok, refused = quietly(advance_guarded, sim, stream, H_NS, H_NS, np.array([TINY]))
    assert ok is True and refused == [('u', HUGE_INPUT)]
    assert sim.x[0] == 0.5 and stream.rejected['u'] == 1


def diverging():
    """``x' = 2**1000 x + u`` from ``x(0) = 2**30``: one Euler frame overflows, any input."""
    return simulation(a=[BIG], b=[1.0], c=[1.0], initial_state=[2.0 ** 30])


def test_a_model_that_diverges_with_the_good_inputs_is_not_blamed_on_them():
    sim, stream = diverging()
    ok, refused = quietly(advance_guarded, sim, stream, 0, H_NS, np.zeros(1))
    assert ok is False and refused == []
    assert not np.isfinite(sim.x[0]) and stream.rejected == {'u': 0}


def test_a_frame_still_not_finite_without_the_refused_samples_is_not_ok():
    """The differing sample is refused (and counted), but the model overflows anyway."""
    sim, stream = diverging()
    stream.offer('u', 1.0, 0)
    ok, refused = quietly(advance_guarded, sim, stream, 0, H_NS, np.zeros(1))
    assert ok is False and refused == [('u', 1.0)]
    assert sim.n == 1 and stream.rejected == {'u': 1}


# --- outputs_guarded ---------------------------------------------------------------------


def feedthrough(b, d):
    """``x' = -x + B [u, w]``, ``y = x + D [u, w]`` at ``x = 2`` (Euler, hold)."""
    return simulation(a=[-1.0], b=b, c=[1.0], d=d, input_names=['u', 'w'],
                      initial_state=[2.0], max_inputs=LIMITS)


def test_finite_outputs_are_returned_as_they_are():
    sim, stream = feedthrough(b=[1.0, 2.0], d=[0.5, 0.25])
    stream.offer('u', 1.0, 0)
    stream.offer('w', 4.0, 0)
    u, y, dx, refused = quietly(outputs_guarded, sim, stream, 10, np.zeros(2))
    assert list(u) == [1.0, 4.0] and refused == []
    assert list(y) == [3.5]                              # 2 + 0.5 * 1 + 0.25 * 4
    assert list(dx) == [7.0]                             # -2 + 1 + 2 * 4


@pytest.mark.parametrize('b, d, y_after, dx_after', [
    ([1.0, 2.0], [BIG, 0.25], 4.0, 14.0),                # y overflows: 2 + 0.25 * 8
    ([BIG, 2.0], [0.5, 0.25], 4.0, 14.0)])               # dx overflows: -2 + 2 * 8
def test_outputs_made_not_finite_by_a_sample_are_computed_again_without_it(
        b, d, y_after, dx_after):
    """``u = 2**40`` overflows ``D u`` or ``B u``; the actuators double the samples."""
    sim, stream = feedthrough(b, d)
    stream.offer('u', HUGE_INPUT, 0)
    stream.offer('w', 4.0, 0)
    stream.offer('u', 0.5, 11)                           # after t = 10: stays
    calls = []

    def actuators(u, t):
        """Record the time asked for, and double the samples."""
        calls.append(t)
        return 2.0 * u
    u, y, dx, refused = quietly(outputs_guarded, sim, stream, 10, np.array([0.0, 4.0]),
                                actuators)
    assert refused == [('u', HUGE_INPUT)]                # w equals the good 4: kept
    assert list(u) == [0.0, 8.0] and list(y) == [y_after] and list(dx) == [dx_after]
    assert calls == [10, 10]
    assert list(stream.sample(10)) == [0.0, 4.0] and list(stream.sample(11)) == [0.5, 4.0]
    assert stream.rejected == {'u': 1, 'w': 0}


def test_outputs_not_finite_with_the_good_inputs_are_left_to_the_caller():
    """``y = 2**1000 x`` at ``x = 2**30`` overflows with no sample at all: nothing refused."""
    sim, stream = simulation(a=[-1.0], b=[1.0], c=[BIG], initial_state=[2.0 ** 30])
    u, y, dx, refused = quietly(outputs_guarded, sim, stream, 0, np.zeros(1))
    assert refused == [] and list(u) == [0.0]
    assert y[0] == math.inf and dx[0] == -(2.0 ** 30)
