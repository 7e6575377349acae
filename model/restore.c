/*
 * restore.c - crews repairing an episode's failures (see restore.h).
 *
 * The candidate set (failed, unclaimed components) is an array with
 * swap-removal, so its order is a deterministic function of the episode's
 * history; the random policy indexes into it. The others break ties
 * explicitly, so their choice does not depend on that order at all, which
 * lets proximity and criticality use indexes instead of scanning it: a grid
 * over the repair sites (nearest.h) and a lazily validated max-heap of
 * criticalities; hybrid scans it with criticality cached per job. Each
 * index returns exactly the candidate the scan would (tests/test_restore.c
 * checks this against a scan kept in the test).
 */
#include "restore.h"
#include "errmsg.h"
#include "nearest.h"
#include "vec.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NO_POS UINT32_MAX
#define TIE_MARK 0x80000000u

typedef struct {
    uint64_t key;
    uint32_t i;
} heap_entry_t;

struct restore_t {
    /* crews */
    size_t crew_cap;
    uint8_t *busy;
    double *done_t, *cx, *cy;
    uint32_t *job;
    /* candidates: the jobs failed and unclaimed, cand[0..n_cand-1] */
    size_t job_cap;
    uint32_t *cand;
    double *dist; /* scratch per candidate */
    uint64_t *crit;
    uint32_t *pos; /* index in cand of each job, NO_POS when not a candidate */
    /* proximity and criticality: grid over the candidates' sites */
    nearest_t *nn;
    /* criticality: max-heap of (criticality, job) entries, validated when
     * they reach the top, and the forest's child lists to find the
     * components a repair makes top-level */
    heap_entry_t *heap;
    size_t n_heap, heap_cap;
    uint32_t *child, *sibling, *stack;
    /* hybrid: each job's criticality, kept current by crit_update */
    bool cache_crit;
    uint64_t *ccache;
    uint32_t *bk; /* scratch per candidate: its feeder's backlog */
    /* per-feeder backlog of failed, unrestored components */
    size_t feeder_cap;
    uint32_t *backlog;
    /* output step function */
    step_t *steps;
    size_t n_steps, steps_cap;
};

restore_t *restore_new (void)
{
    return calloc (1, sizeof (restore_t));
}

void restore_destroy (restore_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    restore_t *self = *self_p;
    free (self->busy);
    free (self->done_t);
    free (self->cx);
    free (self->cy);
    free (self->job);
    free (self->cand);
    free (self->dist);
    free (self->crit);
    free (self->pos);
    nearest_destroy (&self->nn);
    free (self->heap);
    free (self->child);
    free (self->sibling);
    free (self->stack);
    free (self->ccache);
    free (self->bk);
    free (self->backlog);
    free (self->steps);
    free (self);
    *self_p = NULL;
}

const step_t *restore_steps (const restore_t *self, size_t *n)
{
    *n = self->n_steps;
    return self->steps;
}

double restore_hazard_end (const float *hour_max_gust, uint32_t n_hours, double safety_gust)
{
    for (uint32_t h = n_hours; h > 0; h--)
        if ((double) hour_max_gust[h - 1] >= safety_gust)
            return (double) h;
    return 0.0;
}

void restore_window_init (restore_window_t *w, uint32_t *next_ok_buf,
                          const float *hour_max_gust, uint32_t n_hours,
                          const config_t *cfg)
{
    double t0 = restore_hazard_end (hour_max_gust, n_hours, cfg->safety_gust);
    uint32_t next = n_hours;
    for (uint32_t h = n_hours; h > 0; h--) {
        uint32_t hh = h - 1;
        bool ok = cfg->repair_start == REPAIR_DURING
                      ? (double) hour_max_gust[hh] < cfg->safety_gust
                      : (double) hh >= t0;
        if (ok)
            next = hh;
        next_ok_buf[hh] = next;
    }
    w->n_hours = n_hours;
    w->t0 = t0;
    w->next_ok = next_ok_buf;
}

/* Earliest time >= t at which a crew may start a job. */
static double s_start_allowed (const restore_window_t *w, double t)
{
    double h = floor (t);
    if (h >= (double) w->n_hours)
        return t;
    uint32_t next = w->next_ok[(uint32_t) h];
    return next == (uint32_t) h ? t : (double) next;
}

static int s_reserve (restore_t *self, uint32_t crews, uint32_t n, uint32_t n_feeders)
{
    const vec_item_t crew_arrays[] = {
        VEC_ITEM (self->busy), VEC_ITEM (self->done_t), VEC_ITEM (self->cx),
        VEC_ITEM (self->cy), VEC_ITEM (self->job),
    };
    const vec_item_t job_arrays[] = {
        VEC_ITEM (self->cand), VEC_ITEM (self->dist), VEC_ITEM (self->crit),
        VEC_ITEM (self->pos), VEC_ITEM (self->child), VEC_ITEM (self->sibling),
        VEC_ITEM (self->stack), VEC_ITEM (self->ccache), VEC_ITEM (self->bk),
    };
    if (vec_reserve_all (&self->crew_cap, crews, crew_arrays,
                         sizeof crew_arrays / sizeof crew_arrays[0]) != 0
        || vec_reserve_all (&self->job_cap, n, job_arrays,
                            sizeof job_arrays / sizeof job_arrays[0]) != 0)
        return -1;
    size_t old_feeders = self->feeder_cap;
    if (VEC_RESERVE (self->backlog, self->feeder_cap, n_feeders) != 0)
        return -1;
    /* Entries are returned to 0 by the end of every run; only new ones
     * need clearing. */
    if (self->feeder_cap > old_feeders)
        memset (self->backlog + old_feeders, 0,
                (self->feeder_cap - old_feeders) * sizeof *self->backlog);
    if (!self->nn && !(self->nn = nearest_new ()))
        return -1;
    /* Steps: at most one per failure time and per completion time. */
    return VEC_RESERVE (self->steps, self->steps_cap, 2 * (size_t) n + 1);
}

static void s_push_step (restore_t *self, double t, uint64_t out)
{
    if (self->n_steps > 0) {
        step_t *last = &self->steps[self->n_steps - 1];
        if (last->out == out)
            return;
        if (last->t == t) {
            last->out = out;
            return;
        }
    }
    self->steps[self->n_steps].t = t;
    self->steps[self->n_steps].out = out;
    self->n_steps++;
}

/* Whether candidate a is better than b on the tie-breaks: nearer, then
 * lower edge id. */
static bool s_nearer (const restore_jobs_t *jobs, double da, uint32_t a, double db, uint32_t b)
{
    if (da != db)
        return da < db;
    return jobs->edge[a] < jobs->edge[b];
}

/* The criticality heap. Invariant: every candidate whose criticality c is
 * > 0 has an entry (c, i); entries whose job is no longer a candidate or
 * whose key is no longer its criticality are stale and dropped when they
 * reach the top. Criticality changes only on a failure or a repair, and
 * only for the component itself, its nearest active ancestor and the
 * active components it has just covered or uncovered (outage.h), so
 * pushing a fresh entry for each of those keeps the invariant. */
static int s_heap_push (restore_t *self, uint64_t key, uint32_t i)
{
    /* The capacity test stays inline: pushes are the criticality policy's
     * inner loop. */
    if (self->n_heap == self->heap_cap
        && VEC_RESERVE (self->heap, self->heap_cap, self->n_heap + 1) != 0)
        return -1;
    heap_entry_t *h = self->heap;
    size_t k = self->n_heap++;
    while (k > 0) {
        size_t up = (k - 1) / 2;
        if (h[up].key >= key)
            break;
        h[k] = h[up];
        k = up;
    }
    h[k].key = key;
    h[k].i = i;
    return 0;
}

static void s_heap_pop (restore_t *self)
{
    heap_entry_t *h = self->heap;
    heap_entry_t last = h[--self->n_heap];
    size_t n = self->n_heap, k = 0;
    for (;;) {
        size_t l = 2 * k + 1;
        if (l >= n)
            break;
        if (l + 1 < n && h[l + 1].key > h[l].key)
            l++;
        if (h[l].key <= last.key)
            break;
        h[k] = h[l];
        k = l;
    }
    if (n > 0)
        h[k] = last;
}

/* Records j's current criticality: in the cache (hybrid), or as a heap
 * entry when j is a candidate and it is > 0 (criticality). */
static int s_crit_note (restore_t *self, const outage_t *outage, uint32_t j)
{
    if (j == OUTAGE_NONE)
        return 0;
    if (self->cache_crit) {
        self->ccache[j] = outage_criticality (outage, j);
        return 0;
    }
    if (self->pos[j] == NO_POS)
        return 0;
    uint64_t c = outage_criticality (outage, j);
    return c > 0 ? s_heap_push (self, c, j) : 0;
}

/* After i failed or was repaired: its nearest active ancestor, and on a
 * repair the active components it covered (the first active ones below
 * it in the forest). */
static int s_crit_update (restore_t *self, const outage_t *outage, uint32_t i, bool repaired)
{
    uint32_t a = outage_forest_parent (outage, i);
    while (a != OUTAGE_NONE && !outage_is_active (outage, a))
        a = outage_forest_parent (outage, a);
    if (s_crit_note (self, outage, a) != 0)
        return -1;
    /* The heap drops entries that fell to 0 lazily; the cache must see
     * the components a failure covers too. */
    if (!repaired && !self->cache_crit)
        return s_crit_note (self, outage, i);
    if (s_crit_note (self, outage, i) != 0)
        return -1;
    uint32_t top = 0;
    for (uint32_t d = self->child[i]; d != OUTAGE_NONE; d = self->sibling[d])
        self->stack[top++] = d;
    while (top > 0) {
        uint32_t d = self->stack[--top];
        if (outage_is_active (outage, d)) {
            if (s_crit_note (self, outage, d) != 0)
                return -1;
            continue;
        }
        for (uint32_t e = self->child[d]; e != OUTAGE_NONE; e = self->sibling[e])
            self->stack[top++] = e;
    }
    return 0;
}

/* Criticality pick: the valid entries at the top key, nearest then lowest
 * edge id among them; when no candidate has a criticality > 0 they all tie
 * at 0 and the nearest candidate wins. Returns a job, or NO_POS on
 * allocation failure. */
static uint32_t s_pick_critical (restore_t *self, const restore_jobs_t *jobs,
                               const outage_t *outage, uint32_t c)
{
    uint32_t n_ties = 0;
    uint64_t top_key = 0;
    while (self->n_heap > 0) {
        heap_entry_t e = self->heap[0];
        if (n_ties > 0 && e.key != top_key)
            break;
        s_heap_pop (self);
        /* A job already among the ties (a duplicate entry) is marked by
         * the high bit of its pos. */
        if (self->pos[e.i] == NO_POS || (self->pos[e.i] & TIE_MARK)
            || outage_criticality (outage, e.i) != e.key)
            continue;
        top_key = e.key;
        self->pos[e.i] |= TIE_MARK;
        self->crit[n_ties++] = e.i; /* crit[] is free scratch here */
    }
    for (uint32_t k = 0; k < n_ties; k++)
        self->pos[self->crit[k]] &= ~TIE_MARK;
    if (n_ties == 0)
        return nearest_query (self->nn, self->cx[c], self->cy[c]);
    uint32_t best = NO_POS;
    double best_d = 0.0;
    for (uint32_t k = 0; k < n_ties; k++) {
        uint32_t i = (uint32_t) self->crit[k];
        double dx = jobs->x[i] - self->cx[c], dy = jobs->y[i] - self->cy[c];
        double d = dx * dx + dy * dy;
        if (best == NO_POS || s_nearer (jobs, d, i, best_d, best)) {
            best = i;
            best_d = d;
        }
    }
    for (uint32_t k = 0; k < n_ties; k++) {
        uint32_t i = (uint32_t) self->crit[k];
        if (i != best && s_heap_push (self, top_key, i) != 0)
            return NO_POS;
    }
    return best;
}

/* Chooses a candidate for crew c at time now: O(1) for random, a grid
 * query for proximity, the heap's top ties for criticality, O(k) for
 * hybrid. Returns its index in cand, or NO_POS on allocation failure. */
static uint32_t s_pick (restore_t *self, const config_t *cfg, const restore_jobs_t *jobs,
                      const restore_window_t *win, const outage_t *outage, rng_t *rng,
                      uint32_t n_cand, uint32_t c, double now)
{
    if (cfg->policy == POLICY_RANDOM)
        return rng_below (rng, n_cand);
    if (cfg->policy == POLICY_PROXIMITY)
        return self->pos[nearest_query (self->nn, self->cx[c], self->cy[c])];
    if (cfg->policy == POLICY_CRITICALITY) {
        uint32_t i = s_pick_critical (self, jobs, outage, c);
        return i == NO_POS ? NO_POS : self->pos[i];
    }

    /* hybrid: its normalisers are maxima over all candidates, so every
     * candidate is scored; one pass gathers each candidate's terms (its
     * criticality from the cache crit_update keeps) and the maxima. */
    uint64_t max_c = 0;
    uint32_t max_b = 0;
    double max_d = 0.0;
    for (uint32_t k = 0; k < n_cand; k++) {
        uint32_t i = self->cand[k];
        double dx = jobs->x[i] - self->cx[c], dy = jobs->y[i] - self->cy[c];
        double d = sqrt (dx * dx + dy * dy);
        uint64_t cr = self->ccache[i];
        uint32_t b = self->backlog[jobs->feeder[i]];
        self->dist[k] = d;
        self->crit[k] = cr;
        self->bk[k] = b;
        max_d = d > max_d ? d : max_d;
        max_c = cr > max_c ? cr : max_c;
        max_b = b > max_b ? b : max_b;
    }
    double bt = 1.0;
    if (cfg->backlog_ramp_h > 0.0) {
        bt = (now - win->t0) / cfg->backlog_ramp_h;
        bt = bt < 0.0 ? 0.0 : bt > 1.0 ? 1.0 : bt;
    }
    const double wbt = cfg->w_b * bt;
    uint32_t best = 0;
    double best_s = -INFINITY;
    for (uint32_t k = 0; k < n_cand; k++) {
        double cn = max_c > 0 ? (double) self->crit[k] / (double) max_c : 0.0;
        double bn = max_b > 0 ? (double) self->bk[k] / (double) max_b : 0.0;
        double dn = max_d > 0.0 ? self->dist[k] / max_d : 0.0;
        double s = cfg->w_c * cn + wbt * bn - cfg->w_d * dn;
        if (k == 0 || s > best_s
            || (s == best_s
                && s_nearer (jobs, self->dist[k], self->cand[k], self->dist[best], self->cand[best]))) {
            best = k;
            best_s = s;
        }
    }
    return best;
}

static void s_cand_remove (restore_t *self, uint32_t *n_cand, uint32_t k)
{
    self->pos[self->cand[k]] = NO_POS;
    self->cand[k] = self->cand[*n_cand - 1];
    if (k < *n_cand - 1)
        self->pos[self->cand[k]] = k;
    (*n_cand)--;
}

/* One run's inputs and progress, shared by its phases. */
typedef struct {
    const config_t *cfg;
    const restore_jobs_t *jobs;
    const restore_window_t *win;
    outage_t *outage;
    rng_t *rng;
    double *restored_t;   /* optional output */
    uint32_t *pick_order; /* optional output */
    bool use_grid;        /* proximity and criticality query the grid */
    bool track_crit;      /* criticality and hybrid follow criticalities */
    double speed_mph;     /* crew speed, metres per hour */
    uint32_t fi;          /* next job to fail */
    uint32_t n_cand, n_restored, n_picked, n_busy;
    double now;
} run_t;

/* The inputs restore_run refuses: no crews or depots, a bad speed, a job
 * out of range or out of failure-time order. */
static int s_check_run (const config_t *cfg, uint32_t n_depots, uint32_t n_feeders,
                        const restore_jobs_t *jobs, char *err, size_t err_len)
{
    if (cfg->crews == 0)
        return err_fail (err, err_len, "%s.crews: must be a positive integer, got 0", cfg->name);
    if (n_depots == 0)
        return err_fail (err, err_len,
                         "restore: the study area has no depot for the crews to start from");
    if (!(cfg->speed_kmh > 0.0) || !isfinite (cfg->speed_kmh))
        return err_fail (err, err_len, "%s.speed_kmh: must be a finite number > 0, got %g",
                         cfg->name, cfg->speed_kmh);
    for (uint32_t i = 0; i < jobs->n; i++) {
        if (jobs->feeder[i] >= n_feeders)
            return err_fail (err, err_len, "restore: job %u feeder %u out of range (%u feeders)",
                             i, jobs->feeder[i], n_feeders);
        if (!(jobs->duration[i] >= 0.0) || !isfinite (jobs->duration[i])
            || !(jobs->fail_t[i] >= 0.0) || !isfinite (jobs->fail_t[i])
            || (i > 0 && jobs->fail_t[i] < jobs->fail_t[i - 1]))
            return err_fail (err, err_len,
                             "restore: job %u has a bad failure time %g or duration %g",
                             i, jobs->fail_t[i], jobs->duration[i]);
    }
    return 0;
}

/* Sizes the scratch, builds the indexes the policy needs (the grid, the
 * forest's child lists) and puts every crew, idle, at its depot. */
static int s_prepare (restore_t *self, const run_t *run, const double *depot_x,
                      const double *depot_y, uint32_t n_depots, uint32_t n_feeders,
                      char *err, size_t err_len)
{
    const restore_jobs_t *jobs = run->jobs;
    const uint32_t n = jobs->n;
    if (s_reserve (self, run->cfg->crews, n, n_feeders) != 0)
        return err_fail (err, err_len, "restore: out of memory for %u jobs and %u crews",
                         n, run->cfg->crews);
    self->cache_crit = run->cfg->policy == POLICY_HYBRID;
    if (run->use_grid && nearest_reset (self->nn, n, jobs->x, jobs->y, jobs->edge) != 0)
        return err_fail (err, err_len, "restore: out of memory for the index of %u jobs", n);
    for (uint32_t i = 0; i < n; i++)
        self->pos[i] = NO_POS;
    self->n_heap = 0;
    if (run->track_crit) {
        for (uint32_t i = 0; i < n; i++) {
            self->child[i] = OUTAGE_NONE;
            self->ccache[i] = 0;
        }
        for (uint32_t i = n; i > 0; i--) {
            uint32_t p = outage_forest_parent (run->outage, i - 1);
            if (p != OUTAGE_NONE) {
                self->sibling[i - 1] = self->child[p];
                self->child[p] = i - 1;
            }
        }
    }
    for (uint32_t c = 0; c < run->cfg->crews; c++) {
        self->busy[c] = 0;
        self->cx[c] = depot_x[c % n_depots];
        self->cy[c] = depot_y[c % n_depots];
    }
    return 0;
}

/* The time of the next event: a failure, a completion, or an idle crew
 * allowed to start on a waiting candidate; INFINITY when there is none. */
static double s_next_time (const restore_t *self, const run_t *run)
{
    const uint32_t crews = run->cfg->crews;
    double tf = run->fi < run->jobs->n ? run->jobs->fail_t[run->fi] : INFINITY;
    double tc = INFINITY;
    for (uint32_t c = 0; c < crews; c++)
        if (self->busy[c] && self->done_t[c] < tc)
            tc = self->done_t[c];
    double tp = (run->n_cand > 0 && run->n_busy < crews) ? s_start_allowed (run->win, run->now)
                                                          : INFINITY;
    double t = tf < tc ? tf : tc;
    return tp < t ? tp : t;
}

/* The components failing by now become candidates. Returns whether any
 * did, or -1 when the criticality queue runs out of memory. */
static int s_arrive (restore_t *self, run_t *run)
{
    const restore_jobs_t *jobs = run->jobs;
    int changed = 0;
    while (run->fi < jobs->n && jobs->fail_t[run->fi] <= run->now) {
        uint32_t fi = run->fi;
        outage_fail (run->outage, fi);
        self->backlog[jobs->feeder[fi]]++;
        self->pos[fi] = run->n_cand;
        self->cand[run->n_cand++] = fi;
        if (run->use_grid)
            nearest_insert (self->nn, fi);
        if (run->track_crit && s_crit_update (self, run->outage, fi, false) != 0)
            return -1;
        run->fi++;
        changed = 1;
    }
    return changed;
}

/* The crews finishing now repair their components and stay where they
 * are, idle. Returns whether any did, or -1 as s_arrive. */
static int s_complete (restore_t *self, run_t *run)
{
    const restore_jobs_t *jobs = run->jobs;
    int changed = 0;
    for (uint32_t c = 0; c < run->cfg->crews; c++) {
        if (!self->busy[c] || self->done_t[c] != run->now)
            continue;
        uint32_t i = self->job[c];
        outage_repair (run->outage, i);
        if (run->track_crit && s_crit_update (self, run->outage, i, true) != 0)
            return -1;
        self->backlog[jobs->feeder[i]]--;
        if (run->restored_t)
            run->restored_t[i] = run->now;
        self->cx[c] = jobs->x[i];
        self->cy[c] = jobs->y[i];
        self->busy[c] = 0;
        run->n_busy--;
        run->n_restored++;
        changed = 1;
    }
    return changed;
}

/* Every idle crew, in crew order, claims the candidate its policy picks
 * and travels there. Returns 0, or -1 as s_arrive. */
static int s_dispatch (restore_t *self, run_t *run)
{
    const restore_jobs_t *jobs = run->jobs;
    for (uint32_t c = 0; c < run->cfg->crews && run->n_cand > 0; c++) {
        if (self->busy[c])
            continue;
        uint32_t k = s_pick (self, run->cfg, jobs, run->win, run->outage, run->rng,
                             run->n_cand, c, run->now);
        if (k == NO_POS)
            return -1;
        uint32_t i = self->cand[k];
        s_cand_remove (self, &run->n_cand, k);
        if (run->use_grid)
            nearest_remove (self->nn, i);
        double dx = jobs->x[i] - self->cx[c], dy = jobs->y[i] - self->cy[c];
        double travel = sqrt (dx * dx + dy * dy) / run->speed_mph;
        self->busy[c] = 1;
        self->job[c] = i;
        self->done_t[c] = run->now + travel + jobs->duration[i];
        run->n_busy++;
        if (run->pick_order)
            run->pick_order[run->n_picked] = i;
        run->n_picked++;
    }
    return 0;
}

int restore_run (restore_t *self, const config_t *cfg,
                 const double *depot_x, const double *depot_y, uint32_t n_depots,
                 uint32_t n_feeders, const restore_jobs_t *jobs,
                 const restore_window_t *win, outage_t *outage, rng_t *policy_rng,
                 double *restored_t, uint32_t *pick_order,
                 char *err, size_t err_len)
{
    const uint32_t n = jobs->n;
    self->n_steps = 0;
    if (n == 0)
        return 0;
    if (s_check_run (cfg, n_depots, n_feeders, jobs, err, err_len) != 0)
        return -1;
    run_t run = {
        .cfg = cfg, .jobs = jobs, .win = win, .outage = outage, .rng = policy_rng,
        .restored_t = restored_t, .pick_order = pick_order,
        .use_grid = cfg->policy == POLICY_PROXIMITY || cfg->policy == POLICY_CRITICALITY,
        .track_crit = cfg->policy == POLICY_CRITICALITY || cfg->policy == POLICY_HYBRID,
        .speed_mph = cfg->speed_kmh * 1000.0,
    };
    if (s_prepare (self, &run, depot_x, depot_y, n_depots, n_feeders, err, err_len) != 0)
        return -1;
    while (run.n_restored < n) {
        double t = s_next_time (self, &run);
        if (!isfinite (t)) {
            /* Unreachable with crews > 0: every candidate is eventually
             * picked and every job completes. Kept as an error, not a hang. */
            err_set (err, err_len, "restore: no next event with %u of %u restored",
                     run.n_restored, n);
            goto fail;
        }
        run.now = t;
        int arrived = s_arrive (self, &run);
        int completed = arrived < 0 ? -1 : s_complete (self, &run);
        if (completed < 0)
            goto oom;
        if (arrived || completed)
            s_push_step (self, run.now, outage_customers_out (outage));
        bool can_start = run.n_cand > 0 && run.n_busy < cfg->crews
                         && s_start_allowed (win, run.now) == run.now;
        if (can_start && s_dispatch (self, &run) != 0)
            goto oom;
    }
    return 0;
oom:
    err_set (err, err_len, "restore: out of memory for the criticality queue");
fail:
    /* Leave the backlog table clean for the next run. */
    for (uint32_t i = 0; i < n; i++)
        self->backlog[jobs->feeder[i]] = 0;
    return -1;
}
