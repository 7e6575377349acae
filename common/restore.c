/*
 * restore.c - crews repairing an episode's failures (see restore.h).
 *
 * The candidate set (failed, unclaimed components) is an array with
 * swap-removal, so its order is a deterministic function of the episode's
 * history; the random policy indexes into it, the others scan it and break
 * ties explicitly, so their choice does not depend on that order at all.
 */
#include "restore.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct restore_t {
    /* crews */
    uint32_t crew_cap;
    uint8_t *busy;
    double *done_t, *cx, *cy;
    uint32_t *job;
    /* candidates: the jobs failed and unclaimed, cand[0..n_cand-1] */
    uint32_t job_cap;
    uint32_t *cand;
    double *dist; /* scratch per candidate */
    uint64_t *crit;
    /* per-feeder backlog of failed, unrestored components */
    uint32_t feeder_cap;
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
static double start_allowed (const restore_window_t *w, double t)
{
    double h = floor (t);
    if (h >= (double) w->n_hours)
        return t;
    uint32_t next = w->next_ok[(uint32_t) h];
    return next == (uint32_t) h ? t : (double) next;
}

#define GROW_TO(ptr, need, type) \
    do { \
        type *p_ = realloc (ptr, (size_t) (need) * sizeof (type)); \
        if (!p_) \
            return -1; \
        ptr = p_; \
    } while (0)

static int reserve (restore_t *self, uint32_t crews, uint32_t n, uint32_t n_feeders)
{
    if (crews > self->crew_cap) {
        GROW_TO (self->busy, crews, uint8_t);
        GROW_TO (self->done_t, crews, double);
        GROW_TO (self->cx, crews, double);
        GROW_TO (self->cy, crews, double);
        GROW_TO (self->job, crews, uint32_t);
        self->crew_cap = crews;
    }
    if (n > self->job_cap) {
        GROW_TO (self->cand, n, uint32_t);
        GROW_TO (self->dist, n, double);
        GROW_TO (self->crit, n, uint64_t);
        self->job_cap = n;
    }
    if (n_feeders > self->feeder_cap) {
        GROW_TO (self->backlog, n_feeders, uint32_t);
        /* Entries are returned to 0 by the end of every run; only new
         * ones need clearing. */
        memset (self->backlog + self->feeder_cap, 0,
                (size_t) (n_feeders - self->feeder_cap) * sizeof (uint32_t));
        self->feeder_cap = n_feeders;
    }
    /* Steps: at most one per failure time and per completion time. */
    size_t need = 2 * (size_t) n + 1;
    if (need > self->steps_cap) {
        GROW_TO (self->steps, need, step_t);
        self->steps_cap = need;
    }
    return 0;
}

static void push_step (restore_t *self, double t, uint64_t out)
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
static bool nearer (const restore_jobs_t *jobs, double da, uint32_t a, double db, uint32_t b)
{
    if (da != db)
        return da < db;
    return jobs->edge[a] < jobs->edge[b];
}

/* Chooses a candidate for crew c at time now. O(k) for proximity and random,
 * O(k * forest depth) for criticality and hybrid. Returns its index in cand. */
static uint32_t pick (restore_t *self, const config_t *cfg, const restore_jobs_t *jobs,
                      const restore_window_t *win, const outage_t *outage, rng_t *rng,
                      uint32_t n_cand, uint32_t c, double now)
{
    if (cfg->policy == POLICY_RANDOM)
        return rng_below (rng, n_cand);

    /* Squared distances order candidates exactly as distances do and save
     * a square root per candidate; only the hybrid score needs the
     * distances themselves. */
    for (uint32_t k = 0; k < n_cand; k++) {
        uint32_t i = self->cand[k];
        double dx = jobs->x[i] - self->cx[c], dy = jobs->y[i] - self->cy[c];
        self->dist[k] = dx * dx + dy * dy;
    }
    uint32_t best = 0;
    if (cfg->policy == POLICY_PROXIMITY) {
        for (uint32_t k = 1; k < n_cand; k++)
            if (nearer (jobs, self->dist[k], self->cand[k], self->dist[best], self->cand[best]))
                best = k;
        return best;
    }
    uint64_t max_c = 0;
    uint32_t max_b = 0;
    for (uint32_t k = 0; k < n_cand; k++) {
        uint32_t i = self->cand[k];
        self->crit[k] = outage_criticality (outage, i);
        if (self->crit[k] > max_c)
            max_c = self->crit[k];
        if (self->backlog[jobs->feeder[i]] > max_b)
            max_b = self->backlog[jobs->feeder[i]];
    }
    if (cfg->policy == POLICY_CRITICALITY) {
        for (uint32_t k = 1; k < n_cand; k++) {
            if (self->crit[k] != self->crit[best]) {
                if (self->crit[k] > self->crit[best])
                    best = k;
            } else if (nearer (jobs, self->dist[k], self->cand[k], self->dist[best], self->cand[best]))
                best = k;
        }
        return best;
    }
    /* hybrid */
    double max_d = 0.0;
    for (uint32_t k = 0; k < n_cand; k++) {
        self->dist[k] = sqrt (self->dist[k]);
        if (self->dist[k] > max_d)
            max_d = self->dist[k];
    }
    double bt = 1.0;
    if (cfg->backlog_ramp_h > 0.0) {
        bt = (now - win->t0) / cfg->backlog_ramp_h;
        bt = bt < 0.0 ? 0.0 : bt > 1.0 ? 1.0 : bt;
    }
    double best_s = -INFINITY;
    for (uint32_t k = 0; k < n_cand; k++) {
        uint32_t i = self->cand[k];
        double cn = max_c > 0 ? (double) self->crit[k] / (double) max_c : 0.0;
        double bn = max_b > 0 ? (double) self->backlog[jobs->feeder[i]] / (double) max_b : 0.0;
        double dn = max_d > 0.0 ? self->dist[k] / max_d : 0.0;
        double s = cfg->w_c * cn + cfg->w_b * bt * bn - cfg->w_d * dn;
        if (k == 0 || s > best_s
            || (s == best_s && nearer (jobs, self->dist[k], i, self->dist[best], self->cand[best]))) {
            best = k;
            best_s = s;
        }
    }
    return best;
}

static void cand_remove (restore_t *self, uint32_t *n_cand, uint32_t k)
{
    self->cand[k] = self->cand[*n_cand - 1];
    (*n_cand)--;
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
    if (cfg->crews == 0) {
        snprintf (err, err_len, "%s.crews: must be a positive integer, got 0", cfg->name);
        return -1;
    }
    if (n_depots == 0) {
        snprintf (err, err_len, "restore: the study area has no depot for the crews to start from");
        return -1;
    }
    if (!(cfg->speed_kmh > 0.0) || !isfinite (cfg->speed_kmh)) {
        snprintf (err, err_len, "%s.speed_kmh: must be a finite number > 0, got %g",
                  cfg->name, cfg->speed_kmh);
        return -1;
    }
    for (uint32_t i = 0; i < n; i++) {
        if (jobs->feeder[i] >= n_feeders) {
            snprintf (err, err_len, "restore: job %u feeder %u out of range (%u feeders)",
                      i, jobs->feeder[i], n_feeders);
            return -1;
        }
        if (!(jobs->duration[i] >= 0.0) || !isfinite (jobs->duration[i])
            || !(jobs->fail_t[i] >= 0.0) || !isfinite (jobs->fail_t[i])
            || (i > 0 && jobs->fail_t[i] < jobs->fail_t[i - 1])) {
            snprintf (err, err_len, "restore: job %u has a bad failure time %g or duration %g",
                      i, jobs->fail_t[i], jobs->duration[i]);
            return -1;
        }
    }
    if (reserve (self, cfg->crews, n, n_feeders) != 0) {
        snprintf (err, err_len, "restore: out of memory for %u jobs and %u crews", n, cfg->crews);
        return -1;
    }
    const uint32_t crews = cfg->crews;
    const double speed_mph = cfg->speed_kmh * 1000.0; /* metres per hour */
    for (uint32_t c = 0; c < crews; c++) {
        self->busy[c] = 0;
        self->cx[c] = depot_x[c % n_depots];
        self->cy[c] = depot_y[c % n_depots];
    }
    uint32_t fi = 0, n_cand = 0, n_restored = 0, n_picked = 0, n_busy = 0;
    double now = 0.0;
    while (n_restored < n) {
        double tf = fi < n ? jobs->fail_t[fi] : INFINITY;
        double tc = INFINITY;
        for (uint32_t c = 0; c < crews; c++)
            if (self->busy[c] && self->done_t[c] < tc)
                tc = self->done_t[c];
        double tp = (n_cand > 0 && n_busy < crews) ? start_allowed (win, now) : INFINITY;
        double t = tf < tc ? tf : tc;
        t = tp < t ? tp : t;
        if (!isfinite (t)) {
            /* Unreachable with crews > 0: every candidate is eventually
             * picked and every job completes. Kept as an error, not a hang. */
            snprintf (err, err_len, "restore: no next event with %u of %u restored", n_restored, n);
            goto fail;
        }
        now = t;
        bool changed = false;
        while (fi < n && jobs->fail_t[fi] <= now) {
            outage_fail (outage, fi);
            self->backlog[jobs->feeder[fi]]++;
            self->cand[n_cand++] = fi;
            fi++;
            changed = true;
        }
        for (uint32_t c = 0; c < crews; c++) {
            if (!self->busy[c] || self->done_t[c] != now)
                continue;
            uint32_t i = self->job[c];
            outage_repair (outage, i);
            self->backlog[jobs->feeder[i]]--;
            if (restored_t)
                restored_t[i] = now;
            self->cx[c] = jobs->x[i];
            self->cy[c] = jobs->y[i];
            self->busy[c] = 0;
            n_busy--;
            n_restored++;
            changed = true;
        }
        if (changed)
            push_step (self, now, outage_customers_out (outage));
        if (n_cand == 0 || n_busy == crews || start_allowed (win, now) != now)
            continue;
        for (uint32_t c = 0; c < crews && n_cand > 0; c++) {
            if (self->busy[c])
                continue;
            uint32_t k = pick (self, cfg, jobs, win, outage, policy_rng, n_cand, c, now);
            uint32_t i = self->cand[k];
            cand_remove (self, &n_cand, k);
            double dx = jobs->x[i] - self->cx[c], dy = jobs->y[i] - self->cy[c];
            double travel = sqrt (dx * dx + dy * dy) / speed_mph;
            self->busy[c] = 1;
            self->job[c] = i;
            self->done_t[c] = now + travel + jobs->duration[i];
            n_busy++;
            if (pick_order)
                pick_order[n_picked] = i;
            n_picked++;
        }
    }
    return 0;
fail:
    /* Leave the backlog table clean for the next run. */
    for (uint32_t i = 0; i < n; i++)
        self->backlog[jobs->feeder[i]] = 0;
    return -1;
}
