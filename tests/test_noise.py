"""The counter-based noise generator (auvmslib.noise, docs/noise.md): the recipe bit for bit,
its fast form against its reference form, and its statistics on four million draws.

The statistics come from a vectorized twin of the recipe in numpy (uint64 arithmetic wraps
modulo 2^64 like C's), whose 64-bit words are checked equal to auvmslib.noise's; its floats
may differ from libm's in the last bit, which no statistic can see.
"""
from __future__ import annotations

import math
import random

import numpy as np
import pytest
from scipy import stats

from auvmslib import noise

# The first values of the stream of seed 1, sample 0 (docs/noise.md, "Test vectors").
SEED_1_SAMPLE_0 = ("0x1.535f3b4d728c7p+0", "-0x1.f69acc395f24bp-2", "0x1.b50dd6863498ep-2",
                   "-0x1.39c292f3529adp+1", "0x1.10797a680b593p-2", "-0x1.b8d9591957759p+0",
                   "0x1.2e39cbfeebe6ap-6", "0x1.ef3e77c433b36p-1", "0x1.23d3dda236c0ep-4",
                   "0x1.dc2152953c2dcp+0")


def test_the_key_is_splitmix64s_first_output():
    """SplitMix64 seeded with 0 first returns 0xe220a8397b1dcdaf (Vigna's reference
    splitmix64.c); the key of a seed is that output, and word i of a sample is output
    index * 256 + i of SplitMix64 started at the key."""
    assert noise.stream_key(0) == 0xE220A8397B1DCDAF
    state = noise.stream_key(1)
    outputs = []
    for _ in range(2 * 256 + 4):
        state = (state + noise.GAMMA) & noise.MASK64
        outputs.append(noise.mix64(state))
    key = noise.stream_key(1)
    for index, i in ((0, 0), (0, 3), (1, 0), (2, 3)):
        counter = (key + (index * 256 + i + 1) * noise.GAMMA) & noise.MASK64
        assert noise.mix64(counter) == outputs[index * 256 + i]


def test_test_vectors_of_the_documentation():
    assert [v.hex() for v in noise.sample(noise.stream_key(1), 0, 10)] == list(SEED_1_SAMPLE_0)


def test_sample_is_normal_of_every_channel_and_depends_on_nothing_else():
    """The fast form equals the word-by-word reference; a channel's value does not depend on
    how many channels are drawn, nor on the samples drawn before (no state)."""
    rng = random.Random(1)
    for _ in range(400):
        seed = rng.getrandbits(64) - 2**63 if rng.random() < 0.5 else rng.randrange(100)
        index = rng.getrandbits(rng.choice([4, 32, 64, 70]))
        channels = rng.choice([0, 1, 2, 3, 10, 11, 255, 256])
        values = noise.sample(noise.stream_key(seed), index, channels)
        assert values == [noise.normal(seed, index, j) for j in range(channels)]
        assert values == noise.sample(noise.stream_key(seed), index, 256)[:channels]
    key = noise.stream_key(7)
    late = noise.sample(key, 1000, 10)
    assert [noise.sample(key, k, 10) for k in range(1001)][-1] == late
    # seeds and sample indices are taken modulo 2^64
    assert noise.sample(noise.stream_key(-1), 5, 4) == noise.sample(noise.stream_key(2**64 - 1), 5, 4)
    assert noise.sample(key, -1, 4) == noise.sample(key, 2**64 - 1, 4)


def test_channel_counts_and_channels_out_of_range_are_refused():
    with pytest.raises(ValueError, match="0 to 256 channels, not 257"):
        noise.sample(1, 0, 257)
    with pytest.raises(ValueError, match="0 to 255, not -1"):
        noise.normal(1, 0, -1)


# -- statistics ------------------------------------------------------------------------------
def words(key: int, first: int, count: int) -> np.ndarray:
    """The 53-bit words (count, 10) of samples first .. first + count - 1, as uint64."""
    counter = np.uint64(noise._first_counter(key, first)) + (
        np.arange(count, dtype=np.uint64)[:, None] * np.uint64(noise.CHANNEL_STRIDE)
        + np.arange(10, dtype=np.uint64)[None, :]) * np.uint64(noise.GAMMA)
    z = counter
    z = (z ^ (z >> np.uint64(30))) * np.uint64(noise.MIX_MULTIPLIER_1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(noise.MIX_MULTIPLIER_2)
    return (z ^ (z >> np.uint64(31))) >> np.uint64(11)


def normals(key: int, first: int, count: int) -> np.ndarray:
    """Box-Muller of words(): (count, 10) standard normals."""
    w = words(key, first, count)
    radius = np.sqrt(-2.0 * np.log((w[:, 0::2] + np.uint64(1)).astype(float) * noise.UNIT))
    angle = math.tau * (w[:, 1::2].astype(float) * noise.UNIT)
    out = np.empty((count, 10))
    out[:, 0::2], out[:, 1::2] = radius * np.cos(angle), radius * np.sin(angle)
    return out


@pytest.fixture(scope="module")
def draws() -> np.ndarray:
    """400 000 samples of 10 channels (4 million draws) of seed 1 from sample 0."""
    with np.errstate(over="ignore"):  # uint64 products wrap modulo 2^64, as intended
        return normals(noise.stream_key(1), 0, 400_000)


def test_vectorized_twin_is_the_generator():
    key = noise.stream_key(3)
    with np.errstate(over="ignore"):
        w, n = words(key, 2**40, 2000), normals(key, 2**40, 2000)
    for k in range(0, 2000, 7):
        counter = noise._first_counter(key, 2**40 + k)
        assert w[k].tolist() == [noise.mix64((counter + i * noise.GAMMA) & noise.MASK64) >> 11
                                 for i in range(10)]
        np.testing.assert_allclose(n[k], noise.sample(key, 2**40 + k, 10), rtol=1e-14,
                                   atol=1e-15)


def test_mean_and_standard_deviation(draws):
    n = draws.size
    assert abs(draws.mean()) < 4 / math.sqrt(n)
    assert abs(draws.std() - 1) < 4 * math.sqrt(0.5 / n)
    for channel in draws.T:  # each channel alone, 400 000 draws
        assert abs(channel.mean()) < 4 / math.sqrt(channel.size)
        assert abs(channel.std() - 1) < 4 * math.sqrt(0.5 / channel.size)
    assert abs(stats.skew(draws.ravel())) < 4 * math.sqrt(6 / n)
    assert abs(stats.kurtosis(draws.ravel())) < 4 * math.sqrt(24 / n)


def test_no_correlation_between_channels_samples_and_seeds(draws):
    """Pearson correlations within +-4 standard errors (1/sqrt(N)): between any two channels
    of a sample (the two of a Box-Muller pair included), between consecutive samples of a
    channel, and between the streams of neighbouring seeds."""
    limit = 4 / math.sqrt(len(draws))
    channels = np.corrcoef(draws.T)
    assert np.abs(channels - np.eye(10)).max() < limit
    for channel in draws.T:
        assert abs(np.corrcoef(channel[:-1], channel[1:])[0, 1]) < limit
    with np.errstate(over="ignore"):
        other = normals(noise.stream_key(2), 0, len(draws))
    assert np.abs(np.corrcoef(draws.T, other.T)[:10, 10:]).max() < limit


def test_distribution_is_normal_by_kolmogorov_smirnov_and_chi_square(draws):
    values = draws.ravel()
    assert stats.kstest(values, "norm").pvalue > 1e-3
    # 100 equiprobable bins of N(0, 1)
    edges = stats.norm.ppf(np.linspace(0, 1, 101))
    counts, _ = np.histogram(values, bins=edges)
    assert stats.chisquare(counts).pvalue > 1e-3
    # the uniforms themselves: the angle words over [0, 1)
    with np.errstate(over="ignore"):
        angles = words(noise.stream_key(1), 0, 100_000)[:, 1::2].ravel().astype(float) * noise.UNIT
    assert stats.kstest(angles, "uniform").pvalue > 1e-3
