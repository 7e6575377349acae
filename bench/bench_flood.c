/*
 * bench_flood.c - in-process coupled power-flooding episodes per second on
 * a synthetic area for one bundled event (not a test).
 *
 *   bench_flood [EPISODES [PRESET [EVENT]]]
 *   defaults: 300 city <strongest bundled event>
 *
 * Runs the reference configuration with the sewer layer on (config_defaults,
 * whose flood fields are the MODEL.md 7 defaults, with flood = true):
 * each episode is the power episode, engine_node_outages for the pumps'
 * buses and flood_run. Prints the set-up times, coupled episodes/s on one
 * core, the time share of the flood layer, the share of flood-positive
 * episodes (any flooded customer / any flooded area), the flood layer's
 * work counters and the process's peak RSS.
 */
#include "engine.h"
#include "flood.h"
#include "rng.h"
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
    uint32_t episodes = argc > 1 ? (uint32_t) strtoul (argv[1], NULL, 10) : 300;
    const char *preset = argc > 2 ? argv[2] : "city";
    const char *event_name = argc > 3 && argv[3][0] ? argv[3] : storms_strongest ();
    char err[512];
    if (episodes == 0) {
        fprintf (stderr, "bench_flood: EPISODES must be a positive integer\n");
        return 2;
    }
    double t0 = s_now_s ();
    area_t *area = synth_area (preset, 1, err, sizeof err);
    if (!area) {
        fprintf (stderr, "bench_flood: %s\n", err);
        return 1;
    }
    double t1 = s_now_s ();
    engine_t *eng = NULL;
    flood_t *fl = NULL;
    damage_t *dmg = NULL;
    event_t ev;
    memset (&ev, 0, sizeof ev);
    int rc = 1;
    uint32_t np = area->n_pumps;
    interval_t **iv = calloc (np ? np : 1, sizeof *iv);
    uint32_t *n_iv = calloc (np ? np : 1, sizeof *n_iv);
    size_t *caps = calloc (np ? np : 1, sizeof *caps);
    episode_result_t er = {0};
    flood_result_t fr = {0};
    if (!iv || !n_iv || !caps) {
        fprintf (stderr, "bench_flood: out of memory\n");
        goto done;
    }
    if (!(eng = engine_new (area, err, sizeof err))) {
        fprintf (stderr, "bench_flood: %s\n", err);
        goto done;
    }
    double t2 = s_now_s ();
    if (!(fl = flood_new (area, err, sizeof err))) {
        fprintf (stderr, "bench_flood: %s\n", err);
        goto done;
    }
    double t3 = s_now_s ();
    config_t cfg;
    config_defaults (&cfg);
    cfg.flood = true;
    if (storms_event (event_name, area, &ev, err, sizeof err) != 0
        || !(dmg = damage_new (engine_area (eng), &ev, &cfg, err, sizeof err))) {
        fprintf (stderr, "bench_flood: %s\n", err);
        goto done;
    }
    double t4 = s_now_s ();
    uint32_t pos_cust = 0, pos_area = 0, pumps_down = 0;
    double sum_peak = 0.0, sum_fpeak = 0.0, t_flood = 0.0;
    for (uint32_t i = 0; i < episodes; i++) {
        if (engine_run_episode (eng, dmg, &ev, &cfg, 1, i, &er, err, sizeof err) != 0
            || engine_node_outages (eng, area->pump_power_node, np, iv, n_iv, caps,
                                    err, sizeof err) != 0) {
            fprintf (stderr, "bench_flood: episode %u: %s\n", i, err);
            goto done;
        }
        double ta = s_now_s ();
        rng_t r;
        rng_seed (&r, 1, ev.name, i, RNG_STREAM_FLOOD);
        if (flood_run (fl, &cfg, (const interval_t *const *) iv, n_iv, &r, &fr, err, sizeof err) != 0) {
            fprintf (stderr, "bench_flood: episode %u: %s\n", i, err);
            goto done;
        }
        t_flood += s_now_s () - ta;
        for (uint32_t p = 0; p < np; p++)
            pumps_down += n_iv[p] > 0;
        sum_peak += er.peak;
        pos_cust += fr.cust_peak > 0;
        pos_area += fr.area_peak_m2 > 0;
        sum_fpeak += fr.cust_peak;
    }
    double t5 = s_now_s ();
    flood_stats_t st;
    flood_stats (fl, &st);
    struct rusage ru;
    getrusage (RUSAGE_SELF, &ru);
    printf ("area            %s: %u edges, %llu customers, %u conduits, %u pumps\n", preset,
            area->n_edges, (unsigned long long) area_total_customers (area), area->n_conduits, np);
    printf ("event           %s: %u hours\n", ev.name, ev.n_hours);
    printf ("setup           area %.3f s, engine %.3f s, flood %.3f s, damage sampler %.3f s\n",
            t1 - t0, t2 - t1, t3 - t2, t4 - t3);
    printf ("episodes        %u coupled in %.3f s: %.1f episodes/s (one core); flood layer "
            "%.1f %% of the time\n", episodes, t5 - t4, episodes / (t5 - t4),
            100.0 * t_flood / (t5 - t4));
    printf ("power           mean peak %.0f customers; pumps losing power %.2f per episode\n",
            sum_peak / episodes, (double) pumps_down / episodes);
    printf ("flood-positive  %u (%.1f %%) with a flooded customer, %u (%.1f %%) with flooded "
            "area; mean flooded-customer peak %.1f\n", pos_cust, 100.0 * pos_cust / episodes,
            pos_area, 100.0 * pos_area / episodes, sum_fpeak / episodes);
    printf ("flood work      %llu fast-path runs, %llu hours (%llu reused), %llu buffers, "
            "%llu unions, cache rebuilds %llu local / %llu full, %llu point tests\n",
            (unsigned long long) st.fast_runs, (unsigned long long) st.hours,
            (unsigned long long) st.hours_reused, (unsigned long long) st.buffers,
            (unsigned long long) st.unions, (unsigned long long) st.cache_local,
            (unsigned long long) st.cache_full, (unsigned long long) st.point_tests);
    printf ("peak RSS        %.1f MiB\n", ru.ru_maxrss / 1024.0);
    rc = 0;
done:
    for (uint32_t p = 0; p < np && iv; p++)
        free (iv[p]);
    free (iv);
    free (n_iv);
    free (caps);
    flood_result_free (&fr);
    episode_result_free (&er);
    damage_destroy (&dmg);
    event_free (&ev);
    flood_destroy (&fl);
    engine_destroy (&eng);
    area_destroy (&area);
    return rc;
}
