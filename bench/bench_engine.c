/*
 * bench_engine.c - in-process episodes per second of the power model on a
 * synthetic area for one bundled event (not a test).
 *
 *   bench_engine [EPISODES [PRESET [EVENT [POLICY [FDIST [exact]]]]]]
 *   bench_engine --strongest      prints the strongest bundled event's name
 *   defaults: 500 city <strongest> proximity, F = 0.80
 *
 * Runs the reference configuration (config_defaults; POLICY overrides its
 * repair-ordering policy, to compare their costs) on one core and
 * prints the set-up times (area, engine, damage sampler), episodes/s, mean
 * failures and peak per episode, and the process's peak RSS.
 *
 * FDIST makes the fragility factor uncertain, as a spec's distribution
 * would: lognormal:MEDIAN:SIGMA, uniform:MIN:MAX or triangular:MIN:MODE:MAX.
 * Each episode then draws F and runs the way a worker runs it (params.h,
 * damage.h "Parameter uncertainty"): under the sampler of its covering
 * level, built the first time a level is needed and kept, or under one
 * built for it alone beyond the last level. The time of those builds is
 * part of the episodes' time and is also printed on its own. With "exact"
 * every episode gets a sampler built for its own draw instead, and only
 * the episodes are timed, not those builds: the cost the covering
 * samplers are measured against (the same failures, bit for bit apart,
 * in distribution).
 */
#include "damage.h"
#include "dist.h"
#include "engine.h"
#include "params.h"
#include "storms.h"
#include "study.h"
#include "synth.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

static double s_now_s (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + 1e-9 * (double) ts.tv_nsec;
}

/* FDIST as a distribution; 0 / -1. */
static int s_parse_dist (const char *text, dist_t *d)
{
    char name[16];
    double p[3] = {0, 0, 0};
    int n = sscanf (text, "%15[a-z]:%lf:%lf:%lf", name, &p[0], &p[1], &p[2]);
    memset (d, 0, sizeof *d);
    int kind = dist_from_name (name);
    if (kind < 0 || n != 1 + dist_n_params (kind))
        return -1;
    d->kind = (dist_kind_t) kind;
    memcpy (d->p, p, sizeof p);
    char why[128];
    return dist_check (d, why, sizeof why);
}

/* What the uncertain run did besides its episodes. */
typedef struct {
    damage_t *level[8];       /* covering samplers by level (damage.h has 5) */
    double build_s;           /* time spent building samplers */
    uint32_t builds, beyond;  /* samplers built; episodes beyond the last level */
    bool exact;               /* a sampler per episode, its build not timed */
} s_cover_t;

/* Episode i of the uncertain configuration base, the worker's way. */
static int s_uncertain_episode (engine_t *eng, const event_t *ev, const config_t *base, uint32_t i,
                                s_cover_t *cv, episode_result_t *r, char *err, size_t err_len)
{
    config_t cfg, cover;
    param_draw_t draws[PARAM_COUNT];
    params_draw (base, 1, ev->name, i, &cfg, draws);
    int level = cv->exact ? -1 : damage_cover_config (base, &cfg, &cover);
    damage_t *own = NULL;
    const damage_t *d = level >= 0 ? cv->level[level] : NULL;
    if (!d) {
        double t0 = s_now_s ();
        damage_t *made = damage_new (engine_area (eng), ev, level >= 0 ? &cover : &cfg, err,
                                     err_len);
        cv->build_s += s_now_s () - t0;
        if (!made)
            return -1;
        cv->builds++;
        if (level >= 0)
            cv->level[level] = made;
        else {
            own = made;
            cv->beyond++;
        }
        d = made;
    }
    int rc = engine_run_episode (eng, d, ev, &cfg, 1, i, r, err, err_len);
    damage_destroy (&own);
    return rc;
}

int main (int argc, char **argv)
{
    if (argc == 2 && !strcmp (argv[1], "--strongest")) {
        puts (storms_strongest ());
        return 0;
    }
    uint32_t episodes = argc > 1 ? (uint32_t) strtoul (argv[1], NULL, 10) : 500;
    const char *preset = argc > 2 ? argv[2] : "city";
    /* An empty EVENT argument means the default, so POLICY can be given alone. */
    const char *event_name = argc > 3 && argv[3][0] ? argv[3] : storms_strongest ();
    char err[512];
    if (episodes == 0) {
        fprintf (stderr, "bench_engine: EPISODES must be a positive integer\n");
        return 2;
    }
    double t0 = s_now_s ();
    area_t *area = synth_area (preset, 1, err, sizeof err);
    if (!area) {
        fprintf (stderr, "bench_engine: %s\n", err);
        return 1;
    }
    double t1 = s_now_s ();
    engine_t *eng = engine_new (area, err, sizeof err);
    if (!eng) {
        fprintf (stderr, "bench_engine: %s\n", err);
        area_destroy (&area);
        return 1;
    }
    double t2 = s_now_s ();
    event_t ev;
    memset (&ev, 0, sizeof ev);
    config_t cfg;
    config_defaults (&cfg);
    damage_t *dmg = NULL;
    int rc = 1;
    s_cover_t cv;
    memset (&cv, 0, sizeof cv);
    bool uncertain = argc > 5;
    cv.exact = argc > 6 && strcmp (argv[6], "exact") == 0;
    if (uncertain) {
        dist_t *d = &cfg.dist[PARAM_FRAGILITY_FACTOR];
        if (s_parse_dist (argv[5], d) != 0) {
            fprintf (stderr, "bench_engine: FDIST must be lognormal:M:S, uniform:A:B or "
                             "triangular:A:C:B, got %s\n", argv[5]);
            goto done;
        }
        cfg.fragility_factor = dist_median (d);
    }
    if (argc > 4 && argv[4][0]) {
        int p = policy_from_name (argv[4]);
        if (p < 0) {
            fprintf (stderr, "bench_engine: unknown policy %s\n", argv[4]);
            goto done;
        }
        cfg.policy = (policy_t) p;
    }
    if (storms_event (event_name, area, &ev, err, sizeof err) != 0
        || !(dmg = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err))) {
        fprintf (stderr, "bench_engine: %s\n", err);
        goto done;
    }
    double t3 = s_now_s ();
    episode_result_t r = {0};
    double sum_failed = 0.0, sum_peak = 0.0, sum_auc = 0.0;
    for (uint32_t i = 0; i < episodes; i++) {
        int erc = uncertain ? s_uncertain_episode (eng, &ev, &cfg, i, &cv, &r, err, sizeof err)
                            : engine_run_episode (eng, dmg, &ev, &cfg, 1, i, &r, err, sizeof err);
        if (erc != 0) {
            fprintf (stderr, "bench_engine: episode %u: %s\n", i, err);
            episode_result_free (&r);
            goto done;
        }
        sum_failed += r.n_failed;
        sum_peak += r.peak;
        sum_auc += r.auc;
    }
    double t4 = s_now_s ();
    if (cv.exact)
        t4 -= cv.build_s; /* the per-episode builds are not the episodes' cost */
    episode_result_free (&r);
    struct rusage ru;
    getrusage (RUSAGE_SELF, &ru);
    uint64_t customers = area_total_customers (area);
    printf ("area            %s: %u edges, %u feeders, %llu customers, %u patches\n", preset,
            area->n_edges, area->n_feeders, (unsigned long long) customers, area->n_patches);
    printf ("event           %s: %u hours; policy %s\n", ev.name, ev.n_hours,
            policy_name (cfg.policy));
    printf ("setup           area %.3f s, engine %.3f s, damage sampler %.3f s\n",
            t1 - t0, t2 - t1, t3 - t2);
    printf ("exposed         %u components, expected failures %.1f\n",
            damage_n_exposed (dmg), damage_expected_failures (dmg));
    if (uncertain && cv.exact)
        printf ("uncertain F     %s: a sampler built for each episode's own F, %u in %.3f s "
                "(not in the episodes' time)\n", argv[5], cv.builds, cv.build_s);
    else if (uncertain)
        printf ("uncertain F     %s: %u covering samplers built in %.3f s (in the episodes' "
                "time), %u episodes beyond the last level\n", argv[5], cv.builds, cv.build_s,
                cv.beyond);
    printf ("episodes        %u in %.3f s: %.1f episodes/s (one core)\n", episodes, t4 - t3,
            episodes / (t4 - t3));
    printf ("per episode     mean failures %.1f, mean peak %.0f (%.2f %% of customers), "
            "mean AUC %.0f customer-hours\n",
            sum_failed / episodes, sum_peak / episodes,
            customers ? 100.0 * sum_peak / episodes / (double) customers : 0.0, sum_auc / episodes);
    printf ("peak RSS        %.1f MiB\n", ru.ru_maxrss / 1024.0);
    rc = 0;
done:
    for (int k = 0; k < 8; k++)
        damage_destroy (&cv.level[k]);
    damage_destroy (&dmg);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&area);
    return rc;
}
