"""Counter-based Gaussian noise: the project's one generator, the same in Python and in C.

The noise of sensor sample k, channel j is a pure function normal(seed, k, j) (docs/noise.md
gives the recipe bit for bit): SplitMix64 outputs addressed by a counter, turned into 53-bit
uniforms and, a pair at a time, into two standard normals by the Box-Muller transform. No
generator state exists, so an FMU saves none, and the samples do not depend on how time is
cut into communication steps. The C twin is fmus/common/native/model/noise.c; the constants
below are the one source of both (orchestration/native_codegen.py writes them into C).

Integers are Python's unbounded ints reduced modulo 2^64 (masked) wherever the C code's
uint64_t arithmetic wraps around. normal() is the recipe word by word, the reference form;
sample() computes the same words for a whole sample at once (see _packing), the fast form
the plant calls once per sensor sample.
"""
from __future__ import annotations

import functools
import struct
from math import cos, log, sin, sqrt, tau

MASK64 = 0xFFFFFFFFFFFFFFFF
GAMMA = 0x9E3779B97F4A7C15  # SplitMix64's counter increment: 2^64 / golden ratio, odd
MIX_MULTIPLIER_1 = 0xBF58476D1CE4E5B9  # SplitMix64's finalizer (Stafford's Mix13)
MIX_MULTIPLIER_2 = 0x94D049BB133111EB
CHANNEL_STRIDE = 256  # counter values per sample: channels 0..255 (a pair shares two words)
UNIT = 2.0 ** -53  # 53-bit words to floats in [0, 1)


def mix64(z: int) -> int:
    """SplitMix64's output function of a 64-bit word: a bijection with full avalanche."""
    z = ((z ^ (z >> 30)) * MIX_MULTIPLIER_1) & MASK64
    z = ((z ^ (z >> 27)) * MIX_MULTIPLIER_2) & MASK64
    return z ^ (z >> 31)


def stream_key(seed: int) -> int:
    """The key of a seed (any int, taken modulo 2^64): the first output of SplitMix64
    seeded with it, so that neighbouring seeds give unrelated streams."""
    return mix64((seed + GAMMA) & MASK64)


def _first_counter(key: int, index: int) -> int:
    """The counter of word 0 of sample `index`: SplitMix64's state before its output number
    index * CHANNEL_STRIDE when started at key."""
    return (key + (index * CHANNEL_STRIDE + 1) * GAMMA) & MASK64


def _box_muller(radius_word: int, angle_word: int) -> tuple[float, float]:
    """The two normals of a pair of 53-bit words (w >> 11 of two mixed words)."""
    # + 1: the radius's uniform is in (0, 1], so log is finite.
    radius = sqrt(-2.0 * log((radius_word + 1) * UNIT))
    angle = tau * (angle_word * UNIT)
    return radius * cos(angle), radius * sin(angle)


def normal(seed: int, index: int, channel: int) -> float:
    """The noise of sample `index` (taken modulo 2^64), channel `channel` (0 .. 255) of the
    stream of `seed`: word i of the sample is mix64(counter + i GAMMA), channels 2p and
    2p + 1 are the Box-Muller pair of words 2p (radius) and 2p + 1 (angle)."""
    if not 0 <= channel < CHANNEL_STRIDE:
        raise ValueError(f"a noise channel is 0 to {CHANNEL_STRIDE - 1}, not {channel}")
    counter = _first_counter(stream_key(seed), index) + (channel - channel % 2) * GAMMA
    radius_word = mix64(counter & MASK64) >> 11
    angle_word = mix64((counter + GAMMA) & MASK64) >> 11
    return _box_muller(radius_word, angle_word)[channel % 2]


# sample() runs the mixer on all words of a sample in one Python int, a lane of LANE bits
# per word: a 64-bit lane times a 64-bit multiplier stays below 2^128, so it never carries
# into the next lane, and each shift's spill into the neighbouring lane is masked off before
# it could. Python's cost per operation hardly grows with the number of lanes, so a sample of
# 10 words takes about half the time of ten separate mix64 calls.
LANE = 128


@functools.lru_cache(maxsize=None)
def _packing(words: int) -> tuple:
    """For `words` lanes: the lane-wise ones, the counter offsets i GAMMA, the masks of the
    low 64 and 53 bits of every lane, and the layout that unpacks the lanes."""
    ones = sum(1 << (LANE * i) for i in range(words))
    offsets = sum((i * GAMMA) << (LANE * i) for i in range(words))
    layout = struct.Struct("<" + f"Q{(LANE - 64) // 8}x" * words)
    return ones, offsets, MASK64 * ones, (2**53 - 1) * ones, layout, LANE // 8 * words


def sample(key: int, index: int, channels: int) -> list[float]:
    """The standard normals of channels 0 .. channels - 1 of sample `index` of the stream
    `key` (stream_key(seed)): normal(seed, index, j) for each channel j."""
    if not 0 <= channels <= CHANNEL_STRIDE:
        raise ValueError(f"a noise sample has 0 to {CHANNEL_STRIDE} channels, not {channels}")
    pairs = (channels + 1) // 2
    ones, offsets, lanes64, lanes53, layout, size = _packing(2 * pairs)
    z = (_first_counter(key, index) * ones + offsets) & lanes64  # counters, wrapped per lane
    z = (((z ^ (z >> 30)) & lanes64) * MIX_MULTIPLIER_1) & lanes64
    z = (((z ^ (z >> 27)) & lanes64) * MIX_MULTIPLIER_2) & lanes64
    words = layout.unpack((((z ^ (z >> 31)) >> 11) & lanes53).to_bytes(size, "little"))
    values = []
    for p in range(pairs):
        values.extend(_box_muller(words[2 * p], words[2 * p + 1]))
    del values[channels:]
    return values
