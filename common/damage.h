/*
 * damage.h - the failure sampler of engine.h seen from inside the engine
 * and from tests: drawing one episode's failures, and what the sampler
 * knows about the event.
 *
 * damage_new / damage_destroy / damage_key are declared in engine.h; this
 * header adds the calls the engine and the tests need on a built sampler.
 */
#ifndef RESIL_DAMAGE_H
#define RESIL_DAMAGE_H

#include "engine.h"
#include "rng.h"
#include <stddef.h>
#include <stdint.h>

/* Draws one episode's failures from r (which the caller seeds with
 * RNG_STREAM_DAMAGE). Each failure is packed as (hour << 32 | edge id) and
 * the list is sorted ascending, i.e. in (failure hour, edge id) order.
 * *buf is grown with realloc as needed (*cap entries; the caller owns it
 * and frees it). Cost: O(failures + bands) expected, independent of the
 * number of components. Returns the number of failures, or -1 with a
 * message in err on allocation failure. */
int64_t damage_sample (const damage_t *self, rng_t *r, uint64_t **buf, size_t *cap,
                       char *err, size_t err_len);

/* Spatial max gust of each hour of the event (n_hours values, owned by the
 * sampler), for the crew-safety rules. */
const float *damage_hour_max (const damage_t *self, uint32_t *n_hours);

/* Components with a non-zero failure probability over the window. */
uint32_t damage_n_exposed (const damage_t *self);

/* Expected failures per episode, sum over components of p_c. */
double damage_expected_failures (const damage_t *self);

/* The area an engine was built on (engine.c); the sampler reads component
 * kinds, lengths, exposure and patches from it while it is built. */
const area_t *engine_area (const engine_t *eng);

/* The key the sampler was built for (damage_key of its event and config). */
uint64_t damage_built_key (const damage_t *self);

#endif
