/*
 * damage.h - the failure sampler of the power model (MODEL.md section 3):
 * per (event, damage parameters of a configuration) each exposed
 * component's cumulative hazard and the bucketed sampler that draws an
 * episode's failures in time proportional to the number of failures, not
 * components. Workers cache samplers by damage_key(); engine.h runs the
 * episodes that use them.
 *
 * Ownership: damage_new borrows area, event and config only for the call;
 * the caller owns the sampler and frees it with damage_destroy.
 */
#ifndef RESIL_DAMAGE_H
#define RESIL_DAMAGE_H

#include "area.h"
#include "rng.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

typedef struct damage_t damage_t;

/* 64-bit key of everything in (event, config) that the damage model reads:
 * equal keys mean damage_new would build identical samplers. */
uint64_t damage_key (const event_t *ev, const config_t *cfg);

/* Builds the failure sampler for an event under a configuration on an
 * area. Returns NULL with a message in err on bad input (gust array shape,
 * parameters). Caller owns the result. */
damage_t *damage_new (const area_t *area, const event_t *ev,
                      const config_t *cfg, char *err, size_t err_len);
void damage_destroy (damage_t **self_p);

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

/* The key the sampler was built for (damage_key of its event and config). */
uint64_t damage_built_key (const damage_t *self);

#endif
