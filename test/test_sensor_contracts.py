"""
The sensor model's random streams, ROS-free: found by mutation testing (doc/testing.md).

``seed >= 0`` repeats the sequences, ``seed = 0`` included; the sensor's own
noise is ``noise_stddev`` times the first stream spawned from the seed, its
dropout draws the second.
"""

from dynsim_ros.sensors import SensorModel
import numpy as np
import pytest


def _streams(seed):
    """Return the sensor's three generators as documented: spawned from ``seed``."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]


def test_seed_zero_repeats_its_noise():
    first, again = (SensorModel(sample_time=0.1, seed=0, noise_stddev=0.1).sample(1.0)
                    for _ in range(2))
    assert first == again != 1.0


def test_the_own_noise_is_stddev_times_the_first_stream():
    sensor = SensorModel(sample_time=0.1, seed=7, noise_stddev=0.2, bias=0.5)
    noise = _streams(7)[0]
    expected = [1.0 + 0.5 + 0.2 * noise.standard_normal() for _ in range(5)]
    assert [sensor.sample(1.0) for _ in range(5)] == pytest.approx(expected, rel=1e-12)


def test_dropout_draws_the_second_stream():
    sensor = SensorModel(sample_time=0.1, seed=7, dropout_probability=0.5)
    draws = _streams(7)[1]
    expected = [None if draws.random() < 0.5 else 1.0 for _ in range(40)]
    assert [sensor.sample(1.0) for _ in range(40)] == expected
    assert sensor.dropped == expected.count(None)
