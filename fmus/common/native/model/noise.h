/* noise.h: the project's counter-based Gaussian noise; transcribes auvmslib/noise.py, whose
   recipe docs/noise.md specifies bit for bit. The noise of sample k, channel j is a pure
   function of (seed, k, j): there is no generator state to save. */
#ifndef AUVMS_NOISE_H
#define AUVMS_NOISE_H

#include <stdint.h>

/* noise.mix64: SplitMix64's output function. */
uint64_t noise_mix64(uint64_t z);

/* noise.stream_key: the key of a seed (a negative int seed converts modulo 2^64, as
   Python's seed & (2^64 - 1)). */
uint64_t noise_stream_key(uint64_t seed);

/* noise.sample: the standard normals of channels 0 .. channels - 1 (at most
   NOISE_CHANNEL_STRIDE) of sample `index` (modulo 2^64) of the stream `key`. */
void noise_sample(uint64_t key, uint64_t index, int channels, double *values);

/* noise.normal: channel `channel` of sample `index` of the stream of `seed` (NaN for a
   channel outside 0 .. NOISE_CHANNEL_STRIDE - 1, where Python raises ValueError). */
double noise_normal(uint64_t seed, uint64_t index, int channel);

#endif /* AUVMS_NOISE_H */
