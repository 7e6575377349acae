/*
 * study.c - the plain-data side of a resolved study (see study.h): the
 * MODEL.md defaults of a configuration, the name tables of the policy and
 * repair-start enums, and the allocation helpers of events and studies.
 *
 * The JSON side (parsing, validation, sweeps, the study id) lives in spec.c;
 * this file has no dependency beyond libc so that every module can use it.
 */
#include "study.h"

#include <stdlib.h>
#include <string.h>

/*
 * Per-kind fragility start values: theta is the median failing gust in m/s
 * of a 100 m (L_ref) span at F = 1 and vegetation exposure v = 0; beta the
 * lognormal log-standard deviation. Heavier construction (primary) fails at
 * higher gusts than the final drops, with a flatter curve (a larger beta)
 * because long primary spans mix many failure modes; docs/synthetic.md gives
 * the calibration. These are the one place the project's shipped fragility
 * defaults live; they are tuned so that the bundled events give plausible
 * outages (MODEL.md section 3), and a study overrides any of them per
 * configuration.
 */
static const kind_frag_t s_default_frag[KIND_COUNT] = {
    [KIND_PRIMARY]   = { .theta = 85.0, .beta = 0.39 },
    [KIND_LATERAL]   = { .theta = 82.0, .beta = 0.36 },
    [KIND_SECONDARY] = { .theta = 78.0, .beta = 0.33 },
    [KIND_SERVICE]   = { .theta = 74.0, .beta = 0.31 },
};

static const char *const s_policy_names[POLICY_COUNT] = {
    [POLICY_PROXIMITY] = "proximity",
    [POLICY_RANDOM] = "random",
    [POLICY_CRITICALITY] = "criticality",
    [POLICY_HYBRID] = "hybrid",
};

static const char *const s_repair_start_names[] = {
    [REPAIR_AFTER] = "after",
    [REPAIR_DURING] = "during",
};
#define REPAIR_START_COUNT \
    ((int) (sizeof s_repair_start_names / sizeof s_repair_start_names[0]))

const char *policy_name (int policy)
{
    if (policy < 0 || policy >= POLICY_COUNT)
        return NULL;
    return s_policy_names[policy];
}

int policy_from_name (const char *name)
{
    if (!name)
        return -1;
    for (int i = 0; i < POLICY_COUNT; i++)
        if (strcmp (name, s_policy_names[i]) == 0)
            return i;
    return -1;
}

const char *repair_start_name (int rs)
{
    if (rs < 0 || rs >= REPAIR_START_COUNT)
        return NULL;
    return s_repair_start_names[rs];
}

int repair_start_from_name (const char *name)
{
    if (!name)
        return -1;
    for (int i = 0; i < REPAIR_START_COUNT; i++)
        if (strcmp (name, s_repair_start_names[i]) == 0)
            return i;
    return -1;
}

void config_defaults (config_t *cfg)
{
    memset (cfg, 0, sizeof *cfg);
    strcpy (cfg->name, "reference");
    cfg->fragility_factor = 0.80;
    for (int k = 0; k < KIND_COUNT; k++)
        cfg->kind[k] = s_default_frag[k];
    cfg->k_v = 0.5;
    cfg->l_ref = 100.0;
    /* The reference topology has every service drop underground; the
     * topology ablation turns them overhead. */
    cfg->services_overhead = false;
    cfg->crews = 12;
    cfg->repair_min_h = 2.0;
    cfg->repair_max_h = 3.0;
    cfg->speed_kmh = 40.0;
    cfg->policy = POLICY_PROXIMITY;
    cfg->w_c = 1.0;
    cfg->w_b = 1.0;
    cfg->w_d = 1.0;
    cfg->backlog_ramp_h = 24.0;
    cfg->repair_start = REPAIR_AFTER;
    cfg->safety_gust = 17.0;
    /* Coupled power-flooding (MODEL.md section 7) is off unless a
     * configuration asks for it; the numbers are the MODEL.md defaults. */
    cfg->flood = false;
    cfg->flood_delay_h = 1.0;
    cfg->front_min_m = 100.0;
    cfg->front_extra_m = 0.0;
    cfg->grow_min_m = 30.0;
    cfg->grow_max_m = 60.0;
    cfg->r_max_m = 250.0;
    cfg->shrink_min_m = 30.0;
    cfg->shrink_max_m = 60.0;
}

int event_alloc (event_t *ev, uint32_t n_hours, uint32_t n_patches, uint32_t n_observed)
{
    ev->gust = NULL;
    ev->observed = NULL;
    ev->n_hours = n_hours;
    ev->n_patches = n_patches;
    ev->n_observed = n_observed;
    size_t n_gust = (size_t) n_hours * n_patches;
    /* calloc(0, ...) may return NULL legitimately; keep "no data" as NULL
     * so that only a real allocation failure is an error. */
    if (n_gust > 0) {
        ev->gust = calloc (n_gust, sizeof *ev->gust);
        if (!ev->gust)
            goto fail;
    }
    if (n_observed > 0) {
        ev->observed = calloc (n_observed, sizeof *ev->observed);
        if (!ev->observed)
            goto fail;
    }
    return 0;
fail:
    event_free (ev);
    return -1;
}

void event_free (event_t *ev)
{
    if (!ev)
        return;
    free (ev->gust);
    free (ev->observed);
    ev->gust = NULL;
    ev->observed = NULL;
    ev->n_hours = ev->n_patches = ev->n_observed = 0;
}

void study_clear (study_t *s)
{
    if (!s)
        return;
    free (s->event_names);
    free (s->configs);
    memset (s, 0, sizeof *s);
}

void study_compiled_free (area_t **area, event_t **events, uint32_t *n_events)
{
    if (area)
        area_destroy (area);
    if (events && *events) {
        for (uint32_t i = 0; n_events && i < *n_events; i++)
            event_free (&(*events)[i]);
        free (*events);
        *events = NULL;
    }
    if (n_events)
        *n_events = 0;
}
