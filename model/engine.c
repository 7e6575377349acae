/*
 * engine.c - one Monte Carlo episode of the power model (see engine.h).
 *
 * An episode: draw the failures (damage stream), pre-draw one repair
 * duration per failed component in (failure hour, edge id) order (repair
 * stream, so every policy and crew count sees the same duration for the
 * same component), reset the outage forest, run the crews (policy stream
 * for the random policy), and turn the step function into metrics. Every
 * buffer is scratch owned by the engine and fully rewritten, so an episode's
 * result never depends on the episodes run before it. One engine serves one
 * thread at a time.
 */
#include "engine.h"
#include "damage.h"
#include "errmsg.h"
#include "metrics.h"
#include "outage.h"
#include "restore.h"
#include "rng.h"
#include "vec.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct engine_t {
    const area_t *area;
    outage_tree_t *tree;
    double *mid_x, *mid_y;  /* repair site of each edge */
    outage_t *outage;
    restore_t *restore;
    /* per-episode scratch */
    uint64_t *packed;
    size_t packed_cap;
    size_t job_cap;
    uint32_t *j_edge, *j_feeder;
    double *j_t, *j_x, *j_y, *j_dur;
    uint32_t *next_ok;
    size_t next_ok_cap;
    /* The last episode's failures, kept for engine_node_outages: j_rest[i]
     * is when job i's component was restored, edge_job[e] the job index of
     * edge e (OUTAGE_NONE when it did not fail). last_n jobs are mapped;
     * last_ok says the episode completed, so the times are all valid. */
    double *j_rest;
    uint32_t *edge_job;
    uint32_t last_n;
    int last_ok;
    /* engine_feeder_hours scratch: per job its exclusive customers, per
     * feeder an accumulator (zero between calls) and the touched list, and
     * the intervals of one forest chain. */
    double *j_excl;
    double *feeder_acc;
    uint32_t *feeder_touched;
    interval_t *chain;
    size_t chain_cap;
};

const area_t *engine_area (const engine_t *eng)
{
    return eng->area;
}

void episode_result_free (episode_result_t *r)
{
    if (!r)
        return;
    free (r->traj);
    memset (r, 0, sizeof *r);
}

engine_t *engine_new (const area_t *area, char *err, size_t err_len)
{
    if (area_validate (area, err, err_len) != 0)
        return NULL;
    engine_t *self = calloc (1, sizeof *self);
    if (!self) {
        err_set (err, err_len, "engine: out of memory");
        return NULL;
    }
    self->area = area;
    self->tree = outage_tree_new (area, err, err_len);
    if (!self->tree)
        goto fail;
    size_t ne = area->n_edges ? area->n_edges : 1;
    self->mid_x = malloc (ne * sizeof (double));
    self->mid_y = malloc (ne * sizeof (double));
    self->outage = outage_new (self->tree);
    self->restore = restore_new ();
    self->edge_job = malloc (ne * sizeof (uint32_t));
    size_t nf = area->n_feeders ? area->n_feeders : 1;
    self->feeder_acc = calloc (nf, sizeof (double));
    self->feeder_touched = malloc (nf * sizeof (uint32_t));
    if (!self->mid_x || !self->mid_y || !self->outage || !self->restore || !self->edge_job
        || !self->feeder_acc || !self->feeder_touched) {
        err_set (err, err_len, "engine: out of memory for %u edges", area->n_edges);
        goto fail;
    }
    for (uint32_t e = 0; e < area->n_edges; e++) {
        self->mid_x[e] = 0.5 * (area->node_x[area->edge_from[e]] + area->node_x[area->edge_to[e]]);
        self->mid_y[e] = 0.5 * (area->node_y[area->edge_from[e]] + area->node_y[area->edge_to[e]]);
    }
    for (size_t e = 0; e < ne; e++)
        self->edge_job[e] = OUTAGE_NONE;
    return self;
fail:
    engine_destroy (&self);
    return NULL;
}

void engine_destroy (engine_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    engine_t *self = *self_p;
    outage_tree_destroy (&self->tree);
    outage_destroy (&self->outage);
    restore_destroy (&self->restore);
    free (self->mid_x);
    free (self->mid_y);
    free (self->packed);
    free (self->j_edge);
    free (self->j_feeder);
    free (self->j_t);
    free (self->j_x);
    free (self->j_y);
    free (self->j_dur);
    free (self->next_ok);
    free (self->j_rest);
    free (self->edge_job);
    free (self->j_excl);
    free (self->feeder_acc);
    free (self->feeder_touched);
    free (self->chain);
    free (self);
    *self_p = NULL;
}

static int s_reserve_jobs (engine_t *self, uint32_t n)
{
    const vec_item_t arrays[] = {
        VEC_ITEM (self->j_edge), VEC_ITEM (self->j_feeder), VEC_ITEM (self->j_t),
        VEC_ITEM (self->j_x), VEC_ITEM (self->j_y), VEC_ITEM (self->j_dur),
        VEC_ITEM (self->j_rest), VEC_ITEM (self->j_excl),
    };
    return vec_reserve_all (&self->job_cap, n, arrays, sizeof arrays / sizeof arrays[0]);
}

/* The restoration fields the damage sampler does not check. */
static int s_check_restore_config (const config_t *cfg, char *err, size_t err_len)
{
    if (cfg->crews == 0)
        return err_fail (err, err_len, "%s.crews: must be a positive integer, got 0", cfg->name);
    if (!(cfg->repair_min_h >= 0.0) || !(cfg->repair_max_h >= cfg->repair_min_h)
        || !isfinite (cfg->repair_max_h)) {
        return err_fail (err, err_len,
                         "%s.repair: need 0 <= repair_min_h <= repair_max_h, got %g, %g",
                         cfg->name, cfg->repair_min_h, cfg->repair_max_h);
    }
    if (cfg->policy < 0 || cfg->policy >= POLICY_COUNT)
        return err_fail (err, err_len,
                         "%s.policy: unknown policy %d", cfg->name, (int) cfg->policy);
    if (cfg->repair_start != REPAIR_AFTER && cfg->repair_start != REPAIR_DURING)
        return err_fail (err, err_len,
                         "%s.repair_start: unknown rule %d", cfg->name, (int) cfg->repair_start);
    if (!isfinite (cfg->safety_gust) || !isfinite (cfg->w_c) || !isfinite (cfg->w_b)
        || !isfinite (cfg->w_d) || !isfinite (cfg->backlog_ramp_h)) {
        return err_fail (err, err_len,
                         "%s: safety gust, hybrid weights and backlog ramp must be finite",
                         cfg->name);
    }
    return 0;
}

int engine_run_episode (engine_t *eng, const damage_t *dmg, const event_t *ev,
                        const config_t *cfg, uint64_t study_seed,
                        uint32_t episode, episode_result_t *out,
                        char *err, size_t err_len)
{
    const area_t *area = eng->area;
    /* A sampler built for this very configuration, or (parameter
     * uncertainty) one that covers the episode's damage parameters. */
    bool exact = damage_built_key (dmg) == damage_key (ev, cfg);
    if (!exact && !damage_covers (dmg, ev, cfg))
        return err_fail (err, err_len,
                         "engine: the damage sampler was not built for event %s "
                         "under configuration %s, nor does it cover its damage parameters",
                         ev->name, cfg->name);
    if (s_check_restore_config (cfg, err, err_len) != 0)
        return -1;
    /* Forget the previous episode's failures first, so that a failure
     * anywhere below leaves engine_node_outages refusing, not answering
     * from stale data. Cost: the previous episode's failure count. */
    for (uint32_t i = 0; i < eng->last_n; i++)
        eng->edge_job[eng->j_edge[i]] = OUTAGE_NONE;
    eng->last_n = 0;
    eng->last_ok = 0;

    rng_t r;
    rng_seed (&r, study_seed, ev->name, episode, RNG_STREAM_DAMAGE);
    int64_t nf = exact ? damage_sample (dmg, &r, &eng->packed, &eng->packed_cap, err, err_len)
                       : damage_sample_covered (dmg, area, cfg, &r, &eng->packed,
                                                &eng->packed_cap, err, err_len);
    if (nf < 0)
        return -1;
    uint32_t n = (uint32_t) nf;
    if (s_reserve_jobs (eng, n) != 0)
        return err_fail (err, err_len, "engine: out of memory for %u failures", n);
    rng_seed (&r, study_seed, ev->name, episode, RNG_STREAM_REPAIR);
    for (uint32_t i = 0; i < n; i++) {
        uint32_t e = (uint32_t) (eng->packed[i] & 0xffffffffu);
        eng->j_edge[i] = e;
        eng->j_t[i] = (double) (eng->packed[i] >> 32);
        eng->j_x[i] = eng->mid_x[e];
        eng->j_y[i] = eng->mid_y[e];
        eng->j_feeder[i] = area->edge_feeder[e];
        eng->j_dur[i] = rng_range (&r, cfg->repair_min_h, cfg->repair_max_h);
        eng->j_rest[i] = eng->j_t[i];
        eng->edge_job[e] = i;
    }
    eng->last_n = n;
    if (outage_reset (eng->outage, n, eng->j_edge, err, err_len) != 0)
        return -1;

    uint32_t n_hours;
    const float *hour_max = damage_hour_max (dmg, &n_hours);
    if (VEC_RESERVE (eng->next_ok, eng->next_ok_cap, n_hours) != 0)
        return err_fail (err, err_len, "engine: out of memory for %u hours", n_hours);
    restore_window_t win;
    restore_window_init (&win, eng->next_ok, hour_max, n_hours, cfg);

    restore_jobs_t jobs = {
        .n = n, .edge = eng->j_edge, .fail_t = eng->j_t, .x = eng->j_x, .y = eng->j_y,
        .feeder = eng->j_feeder, .duration = eng->j_dur,
    };
    rng_seed (&r, study_seed, ev->name, episode, RNG_STREAM_POLICY);
    if (restore_run (eng->restore, cfg, area->depot_x, area->depot_y, area->n_depots,
                     area->n_feeders, &jobs, &win, eng->outage, &r, eng->j_rest, NULL,
                     err, err_len) != 0)
        return -1;
    size_t n_steps;
    const step_t *steps = restore_steps (eng->restore, &n_steps);
    if (metrics_compute (steps, n_steps, out, err, err_len) != 0)
        return -1;
    out->n_failed = n;
    eng->last_ok = 1;
    return 0;
}

/* Sorts a node's few intervals by start (insertion sort: a path crosses a
 * handful of failures) and merges overlapping or touching ones in place.
 * Empty intervals (restored the instant they failed) are dropped. */
static uint32_t s_merge_intervals (interval_t *iv, uint32_t n)
{
    uint32_t m = 0;
    for (uint32_t i = 0; i < n; i++)
        if (iv[i].end > iv[i].start)
            iv[m++] = iv[i];
    n = m;
    for (uint32_t i = 1; i < n; i++) {
        interval_t x = iv[i];
        uint32_t j = i;
        while (j > 0 && (iv[j - 1].start > x.start
                         || (iv[j - 1].start == x.start && iv[j - 1].end > x.end))) {
            iv[j] = iv[j - 1];
            j--;
        }
        iv[j] = x;
    }
    m = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (m > 0 && iv[i].start <= iv[m - 1].end) {
            if (iv[i].end > iv[m - 1].end)
                iv[m - 1].end = iv[i].end;
        } else
            iv[m++] = iv[i];
    }
    return m;
}

/* A node is de-energised exactly while some component on its path to the
 * substation is failed and unrepaired (MODEL.md 4), so its outage set is
 * the union of [failure, restoration) over the failed components on that
 * path: walking the path through node_in_edge and looking each edge up in
 * edge_job costs the path length, whatever the size of the area. */
int engine_node_outages (const engine_t *eng, const uint32_t *nodes, uint32_t n_nodes,
                         interval_t **intervals, uint32_t *n_intervals, size_t *caps,
                         char *err, size_t err_len)
{
    if (!eng->last_ok)
        return err_fail (err, err_len,
                         "engine_node_outages: no completed episode to report on "
                         "(run an episode first)");
    const area_t *area = eng->area;
    const outage_tree_t *tree = eng->tree;
    for (uint32_t k = 0; k < n_nodes; k++) {
        n_intervals[k] = 0;
        uint32_t v = nodes[k];
        if (v >= area->n_nodes)
            return err_fail (err, err_len, "engine_node_outages: node %u out of range (%u nodes)",
                             v, area->n_nodes);
        uint32_t m = 0;
        for (uint32_t e = tree->node_in_edge[v]; e != OUTAGE_NONE;
             e = tree->node_in_edge[area->edge_from[e]]) {
            uint32_t i = eng->edge_job[e];
            if (i == OUTAGE_NONE)
                continue;
            if (VEC_RESERVE (intervals[k], caps[k], (size_t) m + 1) != 0)
                return err_fail (err, err_len, "engine_node_outages: out of memory");
            intervals[k][m].start = eng->j_t[i];
            intervals[k][m].end = eng->j_rest[i];
            m++;
        }
        n_intervals[k] = m ? s_merge_intervals (intervals[k], m) : 0;
    }
    return 0;
}

int64_t engine_last_failures (const engine_t *eng, const uint32_t **edges,
                              const double **fail_t, const double **rest_t,
                              char *err, size_t err_len)
{
    if (!eng->last_ok)
        return err_fail (err, err_len,
                         "engine_last_failures: no completed episode to report on "
                         "(run an episode first)");
    *edges = eng->j_edge;
    *fail_t = eng->j_t;
    *rest_t = eng->j_rest;
    return (int64_t) eng->last_n;
}

static int s_cmp_u32 (const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *) a, y = *(const uint32_t *) b;
    return (x > y) - (x < y);
}

/* Customers out on a feeder at time t are the union of the subtrees of its
 * failed, unrepaired components. Split each failed component's subtree
 * into the part below no other failed component of the episode (its
 * exclusive customers: its subtree minus its failure-forest children's
 * subtrees, which are disjoint) and the rest; the exclusive customers of
 * job i are out exactly while some job on i's forest chain (i and its
 * forest ancestors) is failed and unrepaired, so they contribute
 * excl[i] * |union of the chain's [failure, restoration) intervals|. The
 * sum over a feeder's jobs is its customer-hours, and the sum over all
 * feeders is the episode's AUC. Cost: failures x forest depth, plus a sort
 * of the touched feeders; the feeders without failures are never read. */
int engine_feeder_hours (engine_t *eng, uint32_t **feeders, double **cust_hours,
                         uint32_t *n, size_t *cap, char *err, size_t err_len)
{
    *n = 0;
    if (!eng->last_ok)
        return err_fail (err, err_len,
                         "engine_feeder_hours: no completed episode to report on "
                         "(run an episode first)");
    const outage_tree_t *tree = eng->tree;
    uint32_t nj = eng->last_n;
    for (uint32_t i = 0; i < nj; i++)
        eng->j_excl[i] = (double) tree->sub_cust[eng->j_edge[i]];
    for (uint32_t i = 0; i < nj; i++) {
        uint32_t p = outage_forest_parent (eng->outage, i);
        if (p != OUTAGE_NONE)
            eng->j_excl[p] -= (double) tree->sub_cust[eng->j_edge[i]];
    }
    uint32_t n_touched = 0;
    for (uint32_t i = 0; i < nj; i++) {
        if (eng->j_excl[i] <= 0.0)
            continue;
        uint32_t m = 0;
        for (uint32_t a = i; a != OUTAGE_NONE; a = outage_forest_parent (eng->outage, a)) {
            if (VEC_RESERVE (eng->chain, eng->chain_cap, (size_t) m + 1) != 0)
                return err_fail (err, err_len, "engine_feeder_hours: out of memory");
            eng->chain[m].start = eng->j_t[a];
            eng->chain[m].end = eng->j_rest[a];
            m++;
        }
        m = s_merge_intervals (eng->chain, m);
        double len = 0.0;
        for (uint32_t k = 0; k < m; k++)
            len += eng->chain[k].end - eng->chain[k].start;
        if (len <= 0.0)
            continue;
        uint32_t f = eng->j_feeder[i];
        if (eng->feeder_acc[f] == 0.0)
            eng->feeder_touched[n_touched++] = f;
        eng->feeder_acc[f] += eng->j_excl[i] * len;
    }
    const vec_item_t out_arrays[] = {VEC_ITEM (*feeders), VEC_ITEM (*cust_hours)};
    if (vec_reserve_all (cap, n_touched, out_arrays, 2) != 0) {
        for (uint32_t k = 0; k < n_touched; k++)
            eng->feeder_acc[eng->feeder_touched[k]] = 0.0;
        return err_fail (err, err_len, "engine_feeder_hours: out of memory for %u feeders",
                         n_touched);
    }
    qsort (eng->feeder_touched, n_touched, sizeof (uint32_t), s_cmp_u32);
    for (uint32_t k = 0; k < n_touched; k++) {
        uint32_t f = eng->feeder_touched[k];
        (*feeders)[k] = f;
        (*cust_hours)[k] = eng->feeder_acc[f];
        eng->feeder_acc[f] = 0.0;
    }
    *n = n_touched;
    return 0;
}
