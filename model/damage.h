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
#include <stdbool.h>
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

/* ---- Parameter uncertainty --------------------------------------------
 *
 * When a damage field (F, a theta, k_v, l_ref) is a distribution, every
 * episode has its own damage parameters, and a sampler built per episode
 * would cost a pass over the whole area each time. Instead an episode is
 * drawn from a sampler built for a *covering* configuration, one whose
 * every hourly hazard is at least the episode's, component by component:
 * each of its candidates (a component whose Poisson process of failure
 * points under the covering hazards has a point in the window) has those
 * points walked in time and each kept with the episode's hazard over the
 * covering one in its hour; the first point kept is the failure, and none
 * kept is no failure. That is exact (Lewis-Shedler thinning: the kept
 * points are a Poisson process of the episode's hazards, so each component
 * fails with its own probability, in the hour its own hazards give), and
 * costs the covering sampler's candidates, each about what a failure costs
 * the exact sampler plus one hazard of the episode's per point.
 *
 * The covering configurations are a few fixed levels of each field's
 * distribution (damage_cover_config), so a worker keeps a handful of
 * samplers per (event, configuration), and which one an episode uses
 * depends only on its own drawn values: results do not depend on the
 * worker, the unit or the order. */

/* Whether any damage field of cfg is a distribution. */
bool damage_uncertain (const config_t *cfg);

/* The covering configuration of an episode: *cover is ep (base with the
 * episode's drawn values, params_draw) with every uncertain damage field
 * of base set to the lowest level of its distribution that covers every
 * drawn value (quantile 0.5, 0.9, 0.99, 0.999 or 0.9999 on the side of
 * more failures; one level for all fields). Returns the level (0-4), or -1
 * when a draw lies beyond the last level, *cover is then ep itself, and
 * the episode needs a sampler built for it (damage_new on ep). */
int damage_cover_config (const config_t *base, const config_t *ep, config_t *cover);

/* Whether the sampler covers cfg on event ev: built on the same event with
 * the same exposure (services_overhead) and betas, F and k_v at least
 * cfg's, every theta and l_ref at most cfg's. */
bool damage_covers (const damage_t *self, const event_t *ev, const config_t *cfg);

/* Draws one episode's failures under cfg from a sampler that covers it
 * (damage_covers; area is the one the sampler was built on), like
 * damage_sample: packed (hour << 32 | edge id), sorted, the count or -1. */
int64_t damage_sample_covered (const damage_t *self, const area_t *area, const config_t *cfg,
                               rng_t *r, uint64_t **buf, size_t *cap, char *err,
                               size_t err_len);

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
