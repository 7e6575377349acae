/*
 * params.h - parameter uncertainty (two-level Monte Carlo): which fields of
 * a configuration may be distributions (dist_t, study.h), and the draw of
 * their values for one episode.
 *
 * The value of uncertain field p in episode i of event e is
 *     dist_quantile (config.dist[p], u),  u = the first rng_uniform of
 *     rng_seed (study seed, e's name, i, param_stream (p)),
 * a stream of its own per (study seed, event, episode, field). So:
 *   - an episode's values are the same on any worker, in any unit, in any
 *     order;
 *   - the failure, repair, policy and flood streams of the episode are not
 *     touched: adding a distribution to one field changes no other draw
 *     (the failures do change when the field is a damage parameter, because
 *     the model then fails components with other probabilities);
 *   - the key has no configuration index: configurations with the same
 *     distribution on a field see the same value of it in episode i, and
 *     different distributions on it are fed the same u (common random
 *     numbers across configurations, as MODEL.md 10 asks of failures).
 */
#ifndef RESIL_PARAMS_H
#define RESIL_PARAMS_H

#include "study.h"
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The field's path as the spec, resil.configs.params and
 * resil.episode_params write it: "fragility_factor",
 * "fragility.primary.theta", "hybrid.w_c", "flood.delay_h". NULL when p is
 * not a param_t. */
const char *param_name (int p);

/* The param_t of a path, or -1. */
int param_from_name (const char *name);

/* The param_t whose value sits at byte offset off of config_t (how the spec
 * parser finds a field's parameter), or -1 when the field there may not be
 * a distribution. */
int param_of_offset (size_t off);

/* The field's value in c. */
double param_get (const config_t *c, int p);

/* Sets the field's value in c. */
void param_set (config_t *c, int p, double v);

/* The random stream of field p (rng_seed's stream argument): 2^31 plus the
 * low 31 bits of the FNV-1a hash of its name, so that it is fixed by the
 * name alone and never one of the model's own streams (rng.h, 1..5). */
uint32_t param_stream (int p);

/* Number of uncertain fields of c (dist[p].kind != DIST_NONE). */
int params_count (const config_t *c);

/* One drawn value. */
typedef struct {
    int field;    /* param_t */
    double value;
} param_draw_t;

/* Draws the uncertain fields of base for episode `episode` of the event
 * named event_name: *out is base with each of them set to its value (and
 * its distribution kept), draws[0 .. n-1] the values in param_t order.
 * Returns n = params_count (base); with n = 0, *out is a copy of base. */
int params_draw (const config_t *base, uint64_t study_seed, const char *event_name,
                 uint32_t episode, config_t *out, param_draw_t draws[PARAM_COUNT]);

#endif
