/*
 * truth.c - the observed trajectory of a bundled event (see truth.h).
 *
 * Two stages, each with its own random stream:
 *   1. the "real" outage: one episode of the engine under the truth
 *      configuration, keyed (TRUTH_SEED, "<event>/truth", episode 0), so its
 *      failures share nothing with any study's episodes (a study seed that
 *      happens to equal TRUTH_SEED still sees another event name);
 *   2. the observation: hourly polygon snapshots intersected with customer
 *      points miss or add customers at the edges of the polygons. Modelled
 *      as a coverage bias times lognormal noise that persists from hour to
 *      hour (AR(1) in log space), rounded to whole customers, drawn from
 *      RNG_STREAM_TRUTH.
 */
#include "truth.h"
#include "engine.h"
#include "errmsg.h"
#include "rng.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The "real" fragility of each bundled event relative to the model's
 * F = 0.80 reference: some events did less damage than their gusts
 * suggest (leaves off, dry soil), others more (saturated ground, full
 * canopy in August). Spread 0.6-1.1 so that both over- and under-severe
 * simulations occur, as in the paper's five events. */
static const struct {
    const char *event;
    double fragility_factor;
} s_truth_f[] = {
    {"2023-03-03-front", 0.75},
    {"2023-03-25-squall", 0.74},
    {"2023-08-24-derecho", 0.92},
    {"2024-10-31-front", 0.80},
    {"2024-04-02-gale", 0.86},
};
#define TRUTH_F_DEFAULT 0.85

/* Truth restoration: a utility with mutual-aid crews working whenever the
 * gusts are below the safety limit. */
#define TRUTH_CREWS 18
#define TRUTH_REPAIR_MIN_H 1.5
#define TRUTH_REPAIR_MAX_H 4.0

/* Observation effect: polygons cover about 93 % of the customers really
 * out (outage polygons are drawn conservatively around confirmed
 * outages); the hour-to-hour error has a log-sd of 0.12 and a lag-one
 * correlation of 0.7 (a polygon drawn too large stays too large for a
 * while). */
#define OBS_COVERAGE 0.93
#define OBS_LOG_SD 0.12
#define OBS_AR 0.7

void truth_config (const char *event_name, config_t *cfg)
{
    config_defaults (cfg);
    snprintf (cfg->name, sizeof cfg->name, "truth");
    cfg->fragility_factor = TRUTH_F_DEFAULT;
    for (size_t i = 0; event_name && i < sizeof s_truth_f / sizeof s_truth_f[0]; i++)
        if (strcmp (event_name, s_truth_f[i].event) == 0)
            cfg->fragility_factor = s_truth_f[i].fragility_factor;
    cfg->crews = TRUTH_CREWS;
    cfg->repair_min_h = TRUTH_REPAIR_MIN_H;
    cfg->repair_max_h = TRUTH_REPAIR_MAX_H;
    cfg->policy = POLICY_CRITICALITY;
    cfg->repair_start = REPAIR_DURING;
}

/* Runs stage 1, the truth episode of ev on area, into res; when failures
 * is not NULL it also copies the episode's failed components into it.
 * The one implementation behind truth_observe and truth_outage, so the
 * observed series and the outage polygons describe the same outage. */
static int s_run_truth_episode (const area_t *area, const event_t *ev, episode_result_t *res,
                              truth_outage_t *failures, char *err, size_t err_len)
{
    int rc = -1;
    engine_t *eng = NULL;
    damage_t *dmg = NULL;
    event_t shadow;
    memset (&shadow, 0, sizeof shadow);
    char eerr[256];

    if (!area || !ev || !ev->gust || ev->n_patches != area->n_patches)
        return err_fail (err, err_len, "truth: event %s does not fit the area's %u patches",
                         ev ? ev->name : "(null)", area ? area->n_patches : 0);
    config_t cfg;
    truth_config (ev->name, &cfg);

    /* The engine seeds by event name; the shadow event carries the truth
     * name and borrows the gusts (never freed here). */
    shadow = *ev;
    shadow.n_observed = 0;
    shadow.observed = NULL;
    int n = snprintf (shadow.name, sizeof shadow.name, "%s/truth", ev->name);
    if (n < 0 || (size_t) n >= sizeof shadow.name)
        return err_fail (err, err_len, "truth: event name %s is too long", ev->name);

    eng = engine_new (area, eerr, sizeof eerr);
    if (!eng) {
        err_set (err, err_len, "truth: %s", eerr);
        goto done;
    }
    dmg = damage_new (engine_area (eng), &shadow, &cfg, eerr, sizeof eerr);
    if (!dmg) {
        err_set (err, err_len, "truth: %s", eerr);
        goto done;
    }
    if (engine_run_episode (eng, dmg, &shadow, &cfg, TRUTH_SEED, 0, res, eerr, sizeof eerr) != 0) {
        err_set (err, err_len, "truth: %s", eerr);
        goto done;
    }
    if (failures) {
        const uint32_t *edges;
        const double *ft, *rt;
        int64_t nf = engine_last_failures (eng, &edges, &ft, &rt, eerr, sizeof eerr);
        if (nf < 0) {
            err_set (err, err_len, "truth: %s", eerr);
            goto done;
        }
        size_t cap = nf ? (size_t) nf : 1;
        failures->edge = malloc (cap * sizeof *failures->edge);
        failures->fail_t = malloc (cap * sizeof *failures->fail_t);
        failures->rest_t = malloc (cap * sizeof *failures->rest_t);
        if (!failures->edge || !failures->fail_t || !failures->rest_t) {
            truth_outage_free (failures);
            err_set (err, err_len, "truth: out of memory for %lld failures", (long long) nf);
            goto done;
        }
        if (nf > 0) { /* a storm that fails nothing has no arrays to copy */
            memcpy (failures->edge, edges, (size_t) nf * sizeof *edges);
            memcpy (failures->fail_t, ft, (size_t) nf * sizeof *ft);
            memcpy (failures->rest_t, rt, (size_t) nf * sizeof *rt);
        }
        failures->n_failed = (uint32_t) nf;
    }
    rc = 0;
done:
    damage_destroy (&dmg);
    engine_destroy (&eng);
    return rc;
}

void truth_outage_free (truth_outage_t *t)
{
    if (!t)
        return;
    free (t->edge);
    free (t->fail_t);
    free (t->rest_t);
    free (t->traj);
    memset (t, 0, sizeof *t);
}

int truth_outage (const area_t *area, const event_t *ev, truth_outage_t *out,
                  char *err, size_t err_len)
{
    episode_result_t res;
    memset (&res, 0, sizeof res);
    memset (out, 0, sizeof *out);
    if (s_run_truth_episode (area, ev, &res, out, err, err_len) != 0) {
        episode_result_free (&res);
        return -1;
    }
    /* The trajectory buffer moves into out; res must not free it. */
    out->n_traj = res.n_traj;
    out->traj = res.traj;
    res.traj = NULL;
    episode_result_free (&res);
    return 0;
}

int truth_observe (const area_t *area, event_t *ev, char *err, size_t err_len)
{
    int rc = -1;
    episode_result_t res;
    memset (&res, 0, sizeof res);
    if (s_run_truth_episode (area, ev, &res, NULL, err, err_len) != 0)
        goto done;

    uint32_t *obs = calloc (res.n_traj ? res.n_traj : 1, sizeof *obs);
    if (!obs) {
        err_set (err, err_len, "truth: out of memory for %u observed hours", res.n_traj);
        goto done;
    }
    rng_t r;
    rng_seed (&r, TRUTH_SEED, ev->name, 0, RNG_STREAM_TRUTH);
    /* Stationary AR(1): start from the stationary distribution. */
    double z = rng_normal (&r);
    const double innov = sqrt (1.0 - OBS_AR * OBS_AR);
    for (uint32_t h = 0; h < res.n_traj; h++) {
        if (h > 0)
            z = OBS_AR * z + innov * rng_normal (&r);
        double m = OBS_COVERAGE * exp (OBS_LOG_SD * z - 0.5 * OBS_LOG_SD * OBS_LOG_SD);
        double v = floor ((double) res.traj[h] * m + 0.5);
        obs[h] = v > (double) UINT32_MAX ? UINT32_MAX : (uint32_t) v;
    }
    free (ev->observed);
    ev->observed = obs;
    ev->n_observed = res.n_traj;
    rc = 0;
done:
    episode_result_free (&res);
    return rc;
}
