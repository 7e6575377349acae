/*
 * study.h - a resolved study: the events, configurations and run settings
 * after the JSON spec has been validated and its sweeps expanded.
 *
 * Everything here is plain data; spec.c builds it from JSON, wire.c turns it
 * into / out of the Study protobuf message, and the engine reads it.
 */
#ifndef RESIL_STUDY_H
#define RESIL_STUDY_H

#include "area.h"
#include <stdbool.h>
#include <stdint.h>

typedef enum {
    POLICY_PROXIMITY = 0,
    POLICY_RANDOM = 1,
    POLICY_CRITICALITY = 2,
    POLICY_HYBRID = 3,
    POLICY_COUNT = 4
} policy_t;

typedef enum {
    REPAIR_AFTER = 0,  /* crews start when the hazard window ends (the paper) */
    REPAIR_DURING = 1  /* crews work in any hour whose max gust < safety_gust */
} repair_start_t;

const char *policy_name (int policy);     /* "proximity", ...; NULL if bad */
int policy_from_name (const char *name);  /* -1 when unknown */
const char *repair_start_name (int rs);   /* "after" / "during" */
int repair_start_from_name (const char *name);

typedef struct {
    double theta; /* median gust in m/s at F = 1 and v = 0 */
    double beta;  /* lognormal log-standard deviation */
} kind_frag_t;

/* A probability distribution over one numeric field of a configuration
 * (parameter uncertainty, docs/study-spec.md): the field is drawn once per
 * episode from it (params.h). dist.h has the arithmetic. */
typedef enum {
    DIST_NONE = 0,        /* the field is a plain number */
    DIST_UNIFORM = 1,     /* p[0] = min, p[1] = max */
    DIST_TRIANGULAR = 2,  /* p[0] = min, p[1] = mode, p[2] = max */
    DIST_LOGNORMAL = 3,   /* p[0] = median, p[1] = sigma (of the log) */
    DIST_COUNT = 4
} dist_kind_t;

typedef struct {
    dist_kind_t kind;
    double p[3];
} dist_t;

/* The fields a distribution may be put on (params.c names them and says
 * why the others may not). The order is only an index into config_t.dist;
 * nothing reproducible depends on it (each field's random stream is keyed
 * by its name). */
typedef enum {
    PARAM_FRAGILITY_FACTOR = 0,
    PARAM_THETA_PRIMARY,
    PARAM_THETA_LATERAL,
    PARAM_THETA_SECONDARY,
    PARAM_THETA_SERVICE,
    PARAM_K_V,
    PARAM_L_REF,
    PARAM_SPEED_KMH,
    PARAM_SAFETY_GUST,
    PARAM_W_C,
    PARAM_W_B,
    PARAM_W_D,
    PARAM_BACKLOG_RAMP_H,
    PARAM_FLOOD_DELAY_H,
    PARAM_FRONT_MIN_M,
    PARAM_FRONT_EXTRA_M,
    PARAM_R_MAX_M,
    PARAM_COUNT
} param_t;

/* One configuration of the model (MODEL.md sections 3-5). */
typedef struct {
    char name[96];
    double fragility_factor;        /* F, default 0.80 */
    kind_frag_t kind[KIND_COUNT];
    double k_v;                     /* default 0.5 */
    double l_ref;                   /* default 100 m */
    bool services_overhead;         /* topology ablation; default false */
    uint32_t crews;                 /* default 12 */
    double repair_min_h, repair_max_h; /* default 2, 3 */
    double speed_kmh;               /* default 40 */
    policy_t policy;                /* default proximity */
    double w_c, w_b, w_d;           /* hybrid weights, default 1, 1, 1 */
    double backlog_ramp_h;          /* b(t) = min(1, t / ramp), default 24 */
    repair_start_t repair_start;    /* default after */
    double safety_gust;             /* crew-safety gust, default 17 m/s */

    /* Coupled power-flooding (MODEL.md section 7). */
    bool flood;                     /* run the sewer layer; default false */
    double flood_delay_h;           /* pump down this long before backup starts, default 1 */
    double front_min_m;             /* upstream front advance per hour, at least; default 100 */
    double front_extra_m;           /* plus U(0, extra) per hour; default 0 */
    double grow_min_m, grow_max_m;  /* buffer growth per hour U(a, b); default 30, 60 */
    double r_max_m;                 /* buffer radius cap; default 250 */
    double shrink_min_m, shrink_max_m; /* recession per hour U(a, b); default 30, 60 */

    /* Parameter uncertainty: dist[p].kind != DIST_NONE makes field p a
     * distribution drawn once per episode; the field itself then holds the
     * distribution's median (what resil.configs.params shows). All
     * DIST_NONE by default. */
    dist_t dist[PARAM_COUNT];
} config_t;

/* Fills a configuration with the MODEL.md defaults and name "reference". */
void config_defaults (config_t *cfg);

/* An event: hourly patch gusts over its weather window, and the observed
 * hourly customers-out trajectory when there is one. */
typedef struct {
    char name[64];
    int64_t start_unix;
    uint32_t n_hours, n_patches;
    float *gust;          /* n_hours * n_patches, [h * n_patches + p] */
    uint32_t n_observed;  /* 0 when the event has no observation */
    uint32_t *observed;   /* hourly customers out, n_observed values */
} event_t;

/* Allocates the gust and observed arrays of ev (zeroed). 0 / -1. */
int event_alloc (event_t *ev, uint32_t n_hours, uint32_t n_patches, uint32_t n_observed);
/* Frees the arrays inside ev (not ev itself). */
void event_free (event_t *ev);

/* Frees a compiled study's area and its array of *n_events events (as
 * study_compile and wire_study_unpack return them; any may be NULL) and
 * resets the pointers and the count. */
void study_compiled_free (area_t **area, event_t **events, uint32_t *n_events);

/* Where the study area comes from. */
typedef struct {
    char generator[32]; /* "synthetic", or "database" for an imported area */
    char preset[32];    /* "tiny", "city" (synthetic only) */
    uint64_t seed;      /* synthetic only */
    char name[64];      /* database only: resil.areas.name */
} area_source_t;

/* Adaptive stopping (spec field "stopping", docs/study-spec.md): the broker
 * issues a cell's episodes rung by rung (min, 2 min, 4 min, ..., max) and
 * stops the cell at the first rung where the 95 % interval of the mean of
 * every listed metric, over the first n episodes in episode order, has a
 * half-width of at most rel_half_width of the mean. */
typedef struct {
    bool on;
    double rel_half_width;
    uint8_t metrics;          /* bit per STATS_* metric: 1 peak, 2 duration, 4 auc */
    uint32_t min, max;        /* max is the study's episodes */
} stopping_t;

typedef struct {
    char name[96];
    char id[128];             /* name + "-" + 12 hex of the spec's hash */
    uint64_t seed;
    uint32_t episodes;        /* per (event, configuration) */
    uint32_t unit_episodes;   /* episodes per work unit, default 50 */
    area_source_t area_source;

    uint32_t n_event_names;   /* events the spec asked for, by name */
    char (*event_names)[64];

    uint32_t n_configs;
    config_t *configs;

    double ladder_tolerance;  /* default 0.05 */
    stopping_t stopping;      /* off unless the spec asks for it */
    char baseline[96];        /* configuration the paired differences are taken against;
                                 "" for the default ("reference" if there is one, else
                                 the first) */
} study_t;

/* Frees what a study_t holds and zeroes it. */
void study_clear (study_t *s);

#endif
