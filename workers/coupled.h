/*
 * coupled.h - the coupled power-flooding part of a worker's episode
 * (MODEL.md 7): after the power episode, the outage intervals of the pumps'
 * power nodes drive the flood layer, and its metrics, peak footprint and
 * flooded customers go into the episode's result message.
 *
 * One coupled_t per compute thread and study area: it owns the flood_t (one
 * GEOS context with the conduit and customer trees, built once) and the
 * per-pump interval buffers, all reused across episodes. It is built only
 * when a unit of a coupled configuration arrives, so power-only studies
 * never pay for the geometry.
 *
 * Ownership: coupled_new borrows the area (it must outlive the coupled_t).
 * coupled_run fills the flood fields of a Resil__EpisodeResult with arrays
 * the caller owns and frees with coupled_result_free.
 */
#ifndef RESIL_COUPLED_H
#define RESIL_COUPLED_H

#include "area.h"
#include "engine.h"
#include "study.h"
#include "resil.pb-c.h"

#include <stddef.h>
#include <stdint.h>

typedef struct coupled_t coupled_t;

/* Builds the flood layer of the area. NULL with a message in err when the
 * area has no sewer layer or its geometry is unusable. Caller owns it. */
coupled_t *coupled_new (const area_t *area, char *err, size_t err_len);
void coupled_destroy (coupled_t **self_p);

/* Runs the flood layer for the episode that eng has just run
 * (engine_run_episode for the same event, configuration and episode): the
 * pumps' power-node outages from engine_node_outages, an rng seeded with
 * (study_seed, event_name, episode, RNG_STREAM_FLOOD), then flood_run.
 * Sets has_flood and every flood field of r; flood_peak_wkb.data and
 * flooded_customers are malloc'd (NULL when empty) and owned by the
 * caller. Returns 0, or -1 with a message and r's flood fields cleared. */
int coupled_run (coupled_t *self, const engine_t *eng, const config_t *cfg,
                 uint64_t study_seed, const char *event_name, uint32_t episode,
                 Resil__EpisodeResult *r, char *err, size_t err_len);

/* Frees the flood arrays coupled_run put into r and clears its flood
 * fields. Safe on a result that has none. */
void coupled_result_free (Resil__EpisodeResult *r);

#endif
