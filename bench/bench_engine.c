/*
 * bench_engine.c - in-process episodes per second of the power model on a
 * synthetic area for one bundled event (not a test).
 *
 *   bench_engine [EPISODES [PRESET [EVENT [POLICY]]]]
 *   bench_engine --strongest      prints the strongest bundled event's name
 *   defaults: 500 city <strongest> proximity
 *
 * Runs the reference configuration (config_defaults; POLICY overrides its
 * repair-ordering policy, to compare their costs) on one core and
 * prints the set-up times (area, engine, damage sampler), episodes/s, mean
 * failures and peak per episode, and the process's peak RSS.
 */
#include "damage.h"
#include "engine.h"
#include "storms.h"
#include "study.h"
#include "synth.h"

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
    if (argc > 4) {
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
        if (engine_run_episode (eng, dmg, &ev, &cfg, 1, i, &r, err, sizeof err) != 0) {
            fprintf (stderr, "bench_engine: episode %u: %s\n", i, err);
            episode_result_free (&r);
            goto done;
        }
        sum_failed += r.n_failed;
        sum_peak += r.peak;
        sum_auc += r.auc;
    }
    double t4 = s_now_s ();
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
    printf ("episodes        %u in %.3f s: %.1f episodes/s (one core)\n", episodes, t4 - t3,
            episodes / (t4 - t3));
    printf ("per episode     mean failures %.1f, mean peak %.0f (%.2f %% of customers), "
            "mean AUC %.0f customer-hours\n",
            sum_failed / episodes, sum_peak / episodes,
            customers ? 100.0 * sum_peak / episodes / (double) customers : 0.0, sum_auc / episodes);
    printf ("peak RSS        %.1f MiB\n", ru.ru_maxrss / 1024.0);
    rc = 0;
done:
    damage_destroy (&dmg);
    event_free (&ev);
    engine_destroy (&eng);
    area_destroy (&area);
    return rc;
}
