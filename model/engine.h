/*
 * engine.h - one Monte Carlo episode of the power model (MODEL.md 3-6).
 *
 * Three layers with different lifetimes, so that nothing is recomputed on
 * the per-episode hot path:
 *   engine_t  - per study area: tree order, subtree customer counts,
 *               Euler-tour intervals. Built once per worker.
 *   damage_t  - per (event, damage parameters of a configuration): each
 *               exposed component's cumulative hazard and the bucketed
 *               sampler that draws an episode's failures in time
 *               proportional to the number of failures, not components.
 *               Cached by the worker with damage_key().
 *   episode   - engine_run_episode(): sample failures, propagate, restore
 *               with crews, build the hourly trajectory and metrics.
 *
 * Ownership: engine_new borrows the area (it must outlive the engine);
 * damage_new (damage.h) borrows area, event and config only for the call. The result
 * struct owns its trajectory buffer and is reused across episodes.
 */
#ifndef RESIL_ENGINE_H
#define RESIL_ENGINE_H

#include "area.h"
#include "damage.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

typedef struct engine_t engine_t;

typedef struct {
    double peak;          /* max customers out */
    double duration;      /* hours from first interruption to last restoration */
    double auc;           /* exact integral of customers out, customer-hours */
    uint32_t n_failed;    /* components that failed */
    uint32_t n_traj;      /* hour marks 0..n_traj-1 from event start */
    uint32_t *traj;       /* customers out at each hour mark */
    size_t traj_cap;      /* allocated length of traj */
} episode_result_t;

/* Frees the trajectory buffer of a result and zeroes it. */
void episode_result_free (episode_result_t *r);

/* Builds the per-area structures. Returns NULL with a message in err when
 * the area is not a valid radial tree. Caller owns the result. */
engine_t *engine_new (const area_t *area, char *err, size_t err_len);
void engine_destroy (engine_t **self_p);

/* The area the engine was built on (borrowed). */
const area_t *engine_area (const engine_t *eng);


/* Runs episode `episode` of the event under cfg, seeded by
 * (study_seed, ev->name, episode, stream). dmg must have been built for the
 * same event and the damage parameters of cfg, or cover them (damage.h,
 * "Parameter uncertainty": cfg is then an episode's drawn configuration and
 * its failures are thinned from dmg's). Fills *out (growing its trajectory
 * buffer as needed). Returns 0, or -1 with a message in err. */
int engine_run_episode (engine_t *eng, const damage_t *dmg, const event_t *ev,
                        const config_t *cfg, uint64_t study_seed,
                        uint32_t episode, episode_result_t *out,
                        char *err, size_t err_len);

/* A time interval [start, end) in hours from event start. */
typedef struct {
    double start, end;
} interval_t;

/* After engine_run_episode: the intervals during which each of the given
 * power nodes was de-energised in that episode (some failed, unrepaired
 * component on its path to the substation), sorted and merged.
 * intervals[i] (capacity caps[i]) is grown with realloc as needed; the
 * arrays are owned by the caller and reused across episodes. Cost: the
 * path length of each node, not the size of the area. Returns 0 / -1. */
int engine_node_outages (const engine_t *eng, const uint32_t *nodes, uint32_t n_nodes,
                         interval_t **intervals, uint32_t *n_intervals, size_t *caps,
                         char *err, size_t err_len);

/* After engine_run_episode: the failed components of that episode, in the
 * order the damage sampler drew them (failure hour, then edge id). Edge
 * (*edges)[i] failed at (*fail_t)[i] hours from the event start and was
 * restored at (*rest_t)[i] >= (*fail_t)[i]; its downstream customers were
 * out during [fail_t, rest_t) unless a failure above covered them. The
 * arrays belong to the engine and stay valid until its next episode or
 * engine_destroy. Returns the number of failures, or -1 with a message in
 * err when no episode has completed. Reading them changes nothing. */
int64_t engine_last_failures (const engine_t *eng, const uint32_t **edges,
                              const double **fail_t, const double **rest_t,
                              char *err, size_t err_len);

/* After engine_run_episode: the customer-hours out of each feeder in that
 * episode (the exact integral of the feeder's customers-out step function;
 * they sum to the episode's AUC). Only feeders with a positive value are
 * listed, in ascending feeder id: feeders[0..*n-1] and cust_hours[0..*n-1].
 * Both arrays (capacity *cap) are owned by the caller, grown with realloc
 * as needed and reused across episodes. Cost: the episode's failures times
 * the depth of their failure forest; feeders without failures are not
 * visited. Returns 0, or -1 with a message in err (no completed episode,
 * out of memory). */
int engine_feeder_hours (engine_t *eng, uint32_t **feeders, double **cust_hours,
                         uint32_t *n, size_t *cap, char *err, size_t err_len);

#endif
