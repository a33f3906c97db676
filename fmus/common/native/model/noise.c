/* noise.c: transcribes auvmslib/noise.py (mix64, stream_key, _first_counter, _box_muller,
   normal, sample: word by word, as normal() writes the recipe); the constants come from
   it through auvms_generated.h. */
#include <math.h>

#include "auvms_generated.h"
#include "noise.h"

uint64_t noise_mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * NOISE_MIX_MULTIPLIER_1;
    z = (z ^ (z >> 27)) * NOISE_MIX_MULTIPLIER_2;
    return z ^ (z >> 31);
}

uint64_t noise_stream_key(uint64_t seed)
{
    return noise_mix64(seed + NOISE_GAMMA);
}

/* _first_counter: SplitMix64's state before output number index * NOISE_CHANNEL_STRIDE. */
static uint64_t first_counter(uint64_t key, uint64_t index)
{
    return key + (index * NOISE_CHANNEL_STRIDE + 1) * NOISE_GAMMA;
}

/* _box_muller: the two normals of a pair of 53-bit words. */
static void box_muller(uint64_t radius_word, uint64_t angle_word, double normals[2])
{
    /* + 1: the radius's uniform is in (0, 1], so log is finite. */
    const double radius = sqrt(-2.0 * log((double)(radius_word + 1) * NOISE_UNIT));
    const double angle = PY_TAU * ((double)angle_word * NOISE_UNIT);
    normals[0] = radius * cos(angle);
    normals[1] = radius * sin(angle);
}

double noise_normal(uint64_t seed, uint64_t index, int channel)
{
    uint64_t counter;
    double pair[2];
    if (channel < 0 || channel >= NOISE_CHANNEL_STRIDE) return NAN;  /* Python: ValueError */
    counter = first_counter(noise_stream_key(seed), index)
              + (uint64_t)(channel - channel % 2) * NOISE_GAMMA;
    box_muller(noise_mix64(counter) >> 11, noise_mix64(counter + NOISE_GAMMA) >> 11, pair);
    return pair[channel % 2];
}

void noise_sample(uint64_t key, uint64_t index, int channels, double *values)
{
    uint64_t counter = first_counter(key, index);
    int j;
    for (j = 0; j < channels; j += 2) {
        double pair[2];
        box_muller(noise_mix64(counter) >> 11, noise_mix64(counter + NOISE_GAMMA) >> 11, pair);
        counter += 2 * NOISE_GAMMA;
        values[j] = pair[0];
        if (j + 1 < channels) values[j + 1] = pair[1];
    }
}
