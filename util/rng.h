/*
 * rng.h - reproducible random streams (MODEL.md section 10).
 *
 * Every draw in an episode comes from a generator keyed only by
 * (study seed, event name, episode index, stream), so an episode gives the
 * same bits on any worker, in any order. The generator is xoshiro256**
 * seeded through SplitMix64 from a hash of the key. State is explicit and
 * owned by the caller; there is no global generator.
 */
#ifndef RESIL_RNG_H
#define RESIL_RNG_H

#include <stdint.h>

/* Streams. The damage stream depends on nothing in a configuration but its
 * damage parameters, so restoration-only differences share failures
 * (common random numbers). */
enum {
    RNG_STREAM_DAMAGE = 1,
    RNG_STREAM_REPAIR = 2,  /* repair durations */
    RNG_STREAM_POLICY = 3,  /* random-policy choices */
    RNG_STREAM_FLOOD = 4,
    RNG_STREAM_TRUTH = 5,   /* the synthetic observed-event process */
    RNG_STREAM_SURVEY = 6   /* the synthetic survey (synth_survey.h) */
};

typedef struct {
    uint64_t s[4];
} rng_t;

/* 64-bit FNV-1a of a NUL-terminated string; used to key events by name. */
uint64_t rng_hash_str (const char *s);

/* Seeds r from the key. */
void rng_seed (rng_t *r, uint64_t study_seed, const char *event_name,
               uint32_t episode, uint32_t stream);

/* Seeds r from a single 64-bit value (generators, tests). */
void rng_seed64 (rng_t *r, uint64_t seed);

uint64_t rng_next (rng_t *r);
/* Uniform on the open interval (0, 1): never 0, never 1. */
double rng_uniform (rng_t *r);
/* Uniform on [a, b). */
double rng_range (rng_t *r, double a, double b);
/* Uniform integer in [0, n), n > 0, without modulo bias. */
uint32_t rng_below (rng_t *r, uint32_t n);
/* Standard normal (polar Box-Muller, no cached second value). */
double rng_normal (rng_t *r);

#endif
