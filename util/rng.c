/*
 * rng.c - reproducible random streams (see rng.h).
 *
 * xoshiro256** (Blackman and Vigna) seeded through SplitMix64. The key
 * (study seed, event, episode, stream) is folded into one 64-bit value by
 * chaining SplitMix64's finaliser over its parts, so that nearby keys
 * (episode 7 and 8) give unrelated states.
 */
#include "rng.h"

#include <math.h>

static uint64_t s_splitmix64 (uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

/* Mixes one more 64-bit word into an accumulated key. */
static uint64_t s_mix_in (uint64_t acc, uint64_t word)
{
    uint64_t x = acc ^ word;
    return s_splitmix64 (&x);
}

static inline uint64_t s_rotl (uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t rng_hash_str (const char *s)
{
    uint64_t h = 0xcbf29ce484222325ULL;
    if (!s)
        return h;
    for (; *s; s++) {
        h ^= (unsigned char) *s;
        h *= 0x100000001b3ULL;
    }
    return h;
}

void rng_seed64 (rng_t *r, uint64_t seed)
{
    uint64_t x = seed;
    for (int i = 0; i < 4; i++)
        r->s[i] = s_splitmix64 (&x);
    /* xoshiro must not start from the all-zero state; SplitMix64 output of
     * four consecutive values is never all zero, but be explicit. */
    if ((r->s[0] | r->s[1] | r->s[2] | r->s[3]) == 0)
        r->s[0] = 1;
}

void rng_seed (rng_t *r, uint64_t study_seed, const char *event_name,
               uint32_t episode, uint32_t stream)
{
    uint64_t k = s_mix_in (0x526573696cULL, study_seed);
    k = s_mix_in (k, rng_hash_str (event_name));
    k = s_mix_in (k, (uint64_t) episode);
    k = s_mix_in (k, (uint64_t) stream << 32 | 0x9e37U);
    rng_seed64 (r, k);
}

uint64_t rng_next (rng_t *r)
{
    uint64_t *s = r->s;
    const uint64_t result = s_rotl (s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = s_rotl (s[3], 45);
    return result;
}

double rng_uniform (rng_t *r)
{
    /* 53 random bits centred in their cell: (k + 0.5) / 2^53 lies strictly
     * inside (0, 1), so log(u) and log(1-u) are always finite. */
    return ((double) (rng_next (r) >> 11) + 0.5) * 0x1.0p-53;
}

double rng_range (rng_t *r, double a, double b)
{
    double u = (double) (rng_next (r) >> 11) * 0x1.0p-53; /* [0, 1) */
    double x = a + (b - a) * u;
    /* Rounding can land exactly on b when b - a is large relative to a. */
    return x < b ? x : a;
}

uint32_t rng_below (rng_t *r, uint32_t n)
{
    /* Lemire's multiply-and-reject: unbiased, one draw in the common case. */
    if (n == 0)
        return 0;
    uint64_t m = (uint64_t) (uint32_t) (rng_next (r) >> 32) * n;
    uint32_t low = (uint32_t) m;
    if (low < n) {
        uint32_t threshold = (uint32_t) (-n) % n;
        while (low < threshold) {
            m = (uint64_t) (uint32_t) (rng_next (r) >> 32) * n;
            low = (uint32_t) m;
        }
    }
    return (uint32_t) (m >> 32);
}

double rng_normal (rng_t *r)
{
    double u, v, s;
    do {
        u = 2.0 * rng_uniform (r) - 1.0;
        v = 2.0 * rng_uniform (r) - 1.0;
        s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    return u * sqrt (-2.0 * log (s) / s);
}
