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
#include "errmsg.h"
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

/* The coupled model of one run: the engine, the flood layer, the damage
 * sampler of the event and the pumps' outage intervals. */
typedef struct {
    const area_t *area;
    engine_t *eng;
    flood_t *fl;
    damage_t *dmg;
    event_t ev;
    config_t cfg;
    uint32_t np;
    interval_t **iv;
    uint32_t *n_iv;
    size_t *caps;
    episode_result_t er;
    flood_result_t fr;
} bench_t;

/* What the episodes add up to. */
typedef struct {
    uint32_t pos_cust, pos_area, pumps_down;
    double sum_peak, sum_fpeak, t_flood;
} sums_t;

static void s_bench_free (bench_t *b)
{
    for (uint32_t p = 0; p < b->np && b->iv; p++)
        free (b->iv[p]);
    free (b->iv);
    free (b->n_iv);
    free (b->caps);
    flood_result_free (&b->fr);
    episode_result_free (&b->er);
    damage_destroy (&b->dmg);
    event_free (&b->ev);
    flood_destroy (&b->fl);
    engine_destroy (&b->eng);
}

/* Runs the episodes, power then flood, adding them up in *sums and the
 * flood layer's own time in sums->t_flood. */
static int s_run_episodes (bench_t *b, uint32_t episodes, sums_t *sums, char *err, size_t err_len)
{
    for (uint32_t i = 0; i < episodes; i++) {
        char why[512];
        if (engine_run_episode (b->eng, b->dmg, &b->ev, &b->cfg, 1, i, &b->er, why,
                                sizeof why) != 0
            || engine_node_outages (b->eng, b->area->pump_power_node, b->np, b->iv, b->n_iv,
                                    b->caps, why, sizeof why) != 0)
            return err_fail (err, err_len, "episode %u: %s", i, why);
        double ta = s_now_s ();
        rng_t r;
        rng_seed (&r, 1, b->ev.name, i, RNG_STREAM_FLOOD);
        if (flood_run (b->fl, &b->cfg, (const interval_t *const *) b->iv, b->n_iv, &r, &b->fr,
                       why, sizeof why) != 0)
            return err_fail (err, err_len, "episode %u: %s", i, why);
        sums->t_flood += s_now_s () - ta;
        for (uint32_t p = 0; p < b->np; p++)
            sums->pumps_down += b->n_iv[p] > 0;
        sums->sum_peak += b->er.peak;
        sums->pos_cust += b->fr.cust_peak > 0;
        sums->pos_area += b->fr.area_peak_m2 > 0;
        sums->sum_fpeak += b->fr.cust_peak;
    }
    return 0;
}

/* The report: set-up times t[0..4] (area, engine, flood, damage, end of
 * set-up), the episodes' time, the sums and the flood layer's counters. */
static void s_print (const bench_t *b, const char *preset, uint32_t episodes, const double *t,
                     double t_end, const sums_t *sm)
{
    const area_t *area = b->area;
    flood_stats_t st;
    flood_stats (b->fl, &st);
    struct rusage ru;
    getrusage (RUSAGE_SELF, &ru);
    double run = t_end - t[4];
    printf ("area            %s: %u edges, %llu customers, %u conduits, %u pumps\n", preset,
            area->n_edges, (unsigned long long) area_total_customers (area), area->n_conduits,
            b->np);
    printf ("event           %s: %u hours\n", b->ev.name, b->ev.n_hours);
    printf ("setup           area %.3f s, engine %.3f s, flood %.3f s, damage sampler %.3f s\n",
            t[1] - t[0], t[2] - t[1], t[3] - t[2], t[4] - t[3]);
    printf ("episodes        %u coupled in %.3f s: %.1f episodes/s (one core); flood layer "
            "%.1f %% of the time\n", episodes, run, episodes / run, 100.0 * sm->t_flood / run);
    printf ("power           mean peak %.0f customers; pumps losing power %.2f per episode\n",
            sm->sum_peak / episodes, (double) sm->pumps_down / episodes);
    printf ("flood-positive  %u (%.1f %%) with a flooded customer, %u (%.1f %%) with flooded "
            "area; mean flooded-customer peak %.1f\n", sm->pos_cust,
            100.0 * sm->pos_cust / episodes, sm->pos_area, 100.0 * sm->pos_area / episodes,
            sm->sum_fpeak / episodes);
    printf ("flood work      %llu fast-path runs, %llu hours (%llu reused), %llu buffers, "
            "%llu unions, cache rebuilds %llu local / %llu full, %llu point tests\n",
            (unsigned long long) st.fast_runs, (unsigned long long) st.hours,
            (unsigned long long) st.hours_reused, (unsigned long long) st.buffers,
            (unsigned long long) st.unions, (unsigned long long) st.cache_local,
            (unsigned long long) st.cache_full, (unsigned long long) st.point_tests);
    printf ("peak RSS        %.1f MiB\n", ru.ru_maxrss / 1024.0);
}

int main (int argc, char **argv)
{
    uint32_t episodes = argc > 1 ? (uint32_t) strtoul (argv[1], NULL, 10) : 300;
    const char *preset = argc > 2 ? argv[2] : "city";
    const char *event_name = argc > 3 && argv[3][0] ? argv[3] : storms_strongest ();
    char err[1024];
    if (episodes == 0) {
        fprintf (stderr, "bench_flood: EPISODES must be a positive integer\n");
        return 2;
    }
    double t[5];
    t[0] = s_now_s ();
    area_t *area = synth_area (preset, 1, err, sizeof err);
    if (!area) {
        fprintf (stderr, "bench_flood: %s\n", err);
        return 1;
    }
    t[1] = s_now_s ();
    bench_t b = {.area = area, .np = area->n_pumps};
    sums_t sums = {0};
    uint32_t np = b.np ? b.np : 1;
    b.iv = calloc (np, sizeof *b.iv);
    b.n_iv = calloc (np, sizeof *b.n_iv);
    b.caps = calloc (np, sizeof *b.caps);
    int rc = 1;
    if (!b.iv || !b.n_iv || !b.caps) {
        fprintf (stderr, "bench_flood: out of memory\n");
        goto done;
    }
    if (!(b.eng = engine_new (area, err, sizeof err)))
        goto fail;
    t[2] = s_now_s ();
    if (!(b.fl = flood_new (area, err, sizeof err)))
        goto fail;
    t[3] = s_now_s ();
    config_defaults (&b.cfg);
    b.cfg.flood = true;
    if (storms_event (event_name, area, &b.ev, err, sizeof err) != 0
        || !(b.dmg = damage_new (engine_area (b.eng), &b.ev, &b.cfg, err, sizeof err)))
        goto fail;
    t[4] = s_now_s ();
    if (s_run_episodes (&b, episodes, &sums, err, sizeof err) != 0)
        goto fail;
    s_print (&b, preset, episodes, t, s_now_s (), &sums);
    rc = 0;
    goto done;
fail:
    fprintf (stderr, "bench_flood: %s\n", err);
done:
    s_bench_free (&b);
    area_destroy (&area);
    return rc;
}
