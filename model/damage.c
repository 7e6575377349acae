/*
 * damage.c - the per-(event, damage parameters) failure sampler
 * (damage.h, MODEL.md section 3).
 *
 * A component's per-hour hazards sum to H_c; it fails within the window
 * with p_c = 1 - exp(-H_c), in the first hour whose cumulative hazard
 * exceeds an Exp(1) draw conditioned on being below H_c. That is exactly
 * the per-hour Bernoulli process with "fails at most once".
 *
 * So that an episode costs O(failures) rather than O(components), the
 * components are bucketed by p_c into power-of-two bands
 * (2^-(k+1), 2^-k]. Within a band the trials of all its components are
 * thinned: geometric skipping picks candidates with the band's upper
 * bound q, each is then accepted with p_c / q, which is exact. A band of m
 * components costs O(1 + m q) draws, about O(1 + 2 x its expected failures).
 * The failure hour is found by re-evaluating that one component's hourly
 * hazards with the same function that summed them.
 */
#include "damage.h"
#include "dist.h"
#include "errmsg.h"
#include "fragility.h"
#include "params.h"
#include "vec.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Band k holds p in (2^-(k+1), 2^-k]; the last band also takes everything
 * smaller, which thinning at its bound still samples exactly. */
#define N_BANDS 64

struct damage_t {
    uint64_t key;
    uint64_t event_key; /* s_event_key of the event it was built for */
    config_t built;     /* the configuration it was built for (damage fields read) */
    uint32_t n_hours, n_patches;
    double *ln_g;      /* ln gust per [h * n_patches + p], -inf where gust <= 0 */
    float *hour_max;   /* spatial max gust per hour */
    double inv_beta[KIND_COUNT];
    uint32_t n_comp;   /* exposed components with p_c > 0, in edge order */
    uint32_t *edge, *patch;
    uint8_t *kind;
    double *scale, *ln_theta, *p;
    uint32_t *by_band; /* component slots in (band, edge) order */
    uint32_t band_start[N_BANDS + 1];
    double expected;
};

static inline uint64_t s_mix64 (uint64_t h, uint64_t w)
{
    uint64_t z = h ^ w;
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static uint64_t s_dbits (double x)
{
    uint64_t u;
    memcpy (&u, &x, sizeof u);
    return u;
}

/* The event's part of damage_key: its name and every gust. */
static uint64_t s_event_key (const event_t *ev)
{
    uint64_t h = 0x64616d616765ULL; /* "damage" */
    h = s_mix64 (h, rng_hash_str (ev->name));
    h = s_mix64 (h, (uint64_t) ev->n_hours << 32 | ev->n_patches);
    size_t n = (size_t) ev->n_hours * ev->n_patches;
    for (size_t i = 0; i < n; i += 2) {
        uint32_t a, b = 0;
        memcpy (&a, &ev->gust[i], sizeof a);
        if (i + 1 < n)
            memcpy (&b, &ev->gust[i + 1], sizeof b);
        h = s_mix64 (h, (uint64_t) a << 32 | b);
    }
    return h;
}

uint64_t damage_key (const event_t *ev, const config_t *cfg)
{
    uint64_t h = s_event_key (ev);
    h = s_mix64 (h, s_dbits (cfg->fragility_factor));
    for (int k = 0; k < KIND_COUNT; k++) {
        h = s_mix64 (h, s_dbits (cfg->kind[k].theta));
        h = s_mix64 (h, s_dbits (cfg->kind[k].beta));
    }
    h = s_mix64 (h, s_dbits (cfg->k_v));
    h = s_mix64 (h, s_dbits (cfg->l_ref));
    h = s_mix64 (h, cfg->services_overhead ? 1 : 0);
    return h;
}

static inline double s_hour_hazard (const damage_t *self, uint32_t i, uint32_t h)
{
    double lg = self->ln_g[(size_t) h * self->n_patches + self->patch[i]];
    if (lg == -INFINITY)
        return 0.0;
    return fragility_hazard_core (self->scale[i], self->ln_theta[i],
                                  self->inv_beta[self->kind[i]], lg);
}

static int s_band_of (double p)
{
    int e;
    double m = frexp (p, &e);
    int k = (m == 0.5) ? 1 - e : -e;
    return k < 0 ? 0 : k >= N_BANDS ? N_BANDS - 1 : k;
}

void damage_destroy (damage_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    damage_t *self = *self_p;
    free (self->ln_g);
    free (self->hour_max);
    free (self->edge);
    free (self->patch);
    free (self->kind);
    free (self->scale);
    free (self->ln_theta);
    free (self->p);
    free (self->by_band);
    free (self);
    *self_p = NULL;
}

/* The event's gusts must match the area's weather patches and be finite. */
static int s_check_event (const area_t *area, const event_t *ev, char *err, size_t err_len)
{
    if (ev->n_patches != area->n_patches)
        return err_fail (err, err_len, "event %s: gusts for %u patches, the study area has %u",
                         ev->name, ev->n_patches, area->n_patches);
    size_t ng = (size_t) ev->n_hours * ev->n_patches;
    if (ng > 0 && !ev->gust)
        return err_fail (err, err_len, "event %s: no gust array", ev->name);
    for (size_t i = 0; i < ng; i++)
        if (!isfinite (ev->gust[i]))
            return err_fail (err, err_len,
                             "event %s: gust of patch %zu in hour %zu is not finite",
                             ev->name, i % ev->n_patches, i / ev->n_patches);
    return 0;
}

/* ln gust per (hour, patch) and the spatial maximum per hour. Returns 0,
 * or -1 when out of memory. */
static int s_gust_tables (damage_t *self, const event_t *ev)
{
    size_t ng = (size_t) ev->n_hours * ev->n_patches;
    self->ln_g = malloc ((ng ? ng : 1) * sizeof *self->ln_g);
    self->hour_max = malloc ((ev->n_hours ? ev->n_hours : 1) * sizeof *self->hour_max);
    if (!self->ln_g || !self->hour_max)
        return -1;
    for (uint32_t h = 0; h < ev->n_hours; h++) {
        float mx = 0.0f;
        for (uint32_t p = 0; p < ev->n_patches; p++) {
            float g = ev->gust[(size_t) h * ev->n_patches + p];
            self->ln_g[(size_t) h * ev->n_patches + p] = g > 0.0f ? log ((double) g) : -INFINITY;
            if (g > mx)
                mx = g;
        }
        self->hour_max[h] = mx;
    }
    return 0;
}

/* The exposed components with a positive failure probability, kept in
 * edge order (slot n); by_band lists the slots by band by a counting sort,
 * which keeps edge order within a band, the order the sampler visits them
 * in. Returns 0, or -1 with a message in err. */
static int s_components (damage_t *self, const area_t *area, const event_t *ev,
                         const config_t *cfg, char *err, size_t err_len)
{
    uint32_t ne = area->n_edges, n = 0;
    uint8_t *band = malloc (ne ? ne : 1);
    self->edge = malloc ((ne ? ne : 1) * sizeof *self->edge);
    self->patch = malloc ((ne ? ne : 1) * sizeof *self->patch);
    self->kind = malloc (ne ? ne : 1);
    self->scale = malloc ((ne ? ne : 1) * sizeof *self->scale);
    self->ln_theta = malloc ((ne ? ne : 1) * sizeof *self->ln_theta);
    self->p = malloc ((ne ? ne : 1) * sizeof *self->p);
    self->by_band = malloc ((ne ? ne : 1) * sizeof *self->by_band);
    if (!band || !self->edge || !self->patch || !self->kind || !self->scale
        || !self->ln_theta || !self->p || !self->by_band) {
        free (band);
        return err_fail (err, err_len, "damage: out of memory for %u components", ne);
    }
    uint32_t count[N_BANDS] = {0};
    for (uint32_t e = 0; e < ne; e++) {
        if (!fragility_exposed (area, cfg, e) || !(area->edge_length[e] > 0.0))
            continue;
        if (area->edge_patch[e] >= area->n_patches || area->edge_kind[e] >= KIND_COUNT) {
            free (band);
            return err_fail (err, err_len,
                             "damage: edge %u has an invalid patch or kind (validate the area)",
                             e);
        }
        /* Fill slot n first so that hour_hazard can evaluate it; the slot
         * is reused when the component turns out to have no hazard. */
        self->edge[n] = e;
        self->patch[n] = area->edge_patch[e];
        self->kind[n] = area->edge_kind[e];
        self->scale[n] = area->edge_length[e] / cfg->l_ref;
        self->ln_theta[n] = fragility_ln_theta_eff (cfg, area->edge_kind[e], area->edge_veg[e]);
        double H = 0.0;
        for (uint32_t h = 0; h < ev->n_hours; h++)
            H += s_hour_hazard (self, n, h);
        if (!(H > 0.0))
            continue;
        self->p[n] = -expm1 (-H);
        self->expected += self->p[n];
        band[n] = (uint8_t) s_band_of (self->p[n]);
        count[band[n]]++;
        n++;
    }
    self->n_comp = n;
    self->band_start[0] = 0;
    for (int k = 0; k < N_BANDS; k++)
        self->band_start[k + 1] = self->band_start[k] + count[k];
    uint32_t cursor[N_BANDS];
    memcpy (cursor, self->band_start, sizeof cursor);
    for (uint32_t i = 0; i < n; i++)
        self->by_band[cursor[band[i]]++] = i;
    free (band);
    return 0;
}

damage_t *damage_new (const area_t *area, const event_t *ev,
                      const config_t *cfg, char *err, size_t err_len)
{
    if (fragility_check_config (cfg, err, err_len) != 0
        || s_check_event (area, ev, err, err_len) != 0)
        return NULL;
    damage_t *self = calloc (1, sizeof *self);
    if (!self || s_gust_tables (self, ev) != 0) {
        err_set (err, err_len, "damage: out of memory for %u components", area->n_edges);
        damage_destroy (&self);
        return NULL;
    }
    self->key = damage_key (ev, cfg);
    self->event_key = s_event_key (ev);
    self->built = *cfg;
    self->n_hours = ev->n_hours;
    self->n_patches = ev->n_patches;
    for (int k = 0; k < KIND_COUNT; k++)
        self->inv_beta[k] = 1.0 / cfg->kind[k].beta;
    if (s_components (self, area, ev, cfg, err, err_len) != 0) {
        damage_destroy (&self);
        return NULL;
    }
    return self;
}

/* Hour of failure of component i given that it fails: the first hour whose
 * cumulative hazard exceeds E, E ~ Exp(1) conditioned on E < H_c. */
static uint32_t s_failure_hour (const damage_t *self, uint32_t i, rng_t *r)
{
    double target = -log1p (-rng_uniform (r) * self->p[i]);
    double cum = 0.0;
    uint32_t last_positive = 0;
    for (uint32_t h = 0; h < self->n_hours; h++) {
        double hz = s_hour_hazard (self, i, h);
        if (hz > 0.0)
            last_positive = h;
        cum += hz;
        if (cum > target)
            return h;
    }
    /* Rounding can leave target a hair above the summed hazard. */
    return last_positive;
}

static int s_push (uint64_t **buf, size_t *cap, size_t n, uint64_t v)
{
    /* The capacity test stays inline: this runs once per failure drawn. */
    if (n >= *cap && VEC_RESERVE (*buf, *cap, n + 1) != 0)
        return -1;
    (*buf)[n] = v;
    return 0;
}

static int s_cmp_u64 (const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *) a, y = *(const uint64_t *) b;
    return (x > y) - (x < y);
}

/* A covered configuration's parts for one candidate component (see
 * damage_sample_covered): the area, for the component's length and
 * vegetation, and the configuration. */
typedef struct {
    const area_t *area;
    const config_t *cfg;
} s_thin_t;

/* The covered configuration's per-hour hazard of candidate i: the covering
 * sampler's ln gust table with the configuration's own span scale and
 * effective theta (beta is the sampler's, damage_covers checked). */
static inline double s_hour_hazard_at (const damage_t *self, uint32_t i, uint32_t h,
                                       double scale, double ln_theta)
{
    double lg = self->ln_g[(size_t) h * self->n_patches + self->patch[i]];
    if (lg == -INFINITY)
        return 0.0;
    return fragility_hazard_core (scale, ln_theta, self->inv_beta[self->kind[i]], lg);
}

/* Whether candidate c of the covering sampler fails under the covered
 * configuration, and in which hour: thinning of a Poisson process (Lewis
 * and Shedler). The sampler's hazards are the rates, hour by hour, of a
 * Poisson process whose first point is the component's failure under the
 * sampler's configuration; a candidate is a component whose process has a
 * point in the window (probability p_c). Keeping each point at time t with
 * probability h'(t) / h(t), the covered configuration's hazard over the
 * sampler's in that hour, leaves a Poisson process of rates h', and its
 * first point is the failure under the covered configuration, in the hour
 * its own hazards give. So the points are walked in time: the first at
 * cumulative hazard E1 (Exp(1) conditioned below H_c, as s_failure_hour
 * draws it), the next ones at E1 + E2 + ..., each kept or not, until one
 * is kept (the failure hour) or the next lies beyond H_c (no failure). The
 * walk reads the sampler's hazards up to the last point, as s_failure_hour
 * does up to the failure, and the covered configuration's only at the
 * hours of points.
 * 1 with *hour set, 0 when no point is kept. */
static int s_thin_candidate (const damage_t *self, uint32_t c, const s_thin_t *thin, rng_t *r,
                             uint32_t *hour)
{
    uint32_t e = self->edge[c];
    double scale = thin->area->edge_length[e] / thin->cfg->l_ref;
    double lt = fragility_ln_theta_eff (thin->cfg, self->kind[c], thin->area->edge_veg[e]);
    double target = -log1p (-rng_uniform (r) * self->p[c]);
    double total = -log1p (-self->p[c]); /* H_c, the sum the walk would reach */
    double cum = 0.0;
    uint32_t last_positive = 0;
    bool first = true;
    for (uint32_t h = 0; h < self->n_hours; h++) {
        double hz = s_hour_hazard (self, c, h);
        if (hz > 0.0)
            last_positive = h;
        cum += hz;
        /* Every point in this hour: kept with h'/h, else the next one. */
        while (cum > target) {
            first = false;
            if (rng_uniform (r) * hz < s_hour_hazard_at (self, c, h, scale, lt)) {
                *hour = h;
                return 1;
            }
            target -= log (rng_uniform (r));
            /* Beyond the window's total hazard there is no further point:
             * most candidates have one, so a rejected one costs no walk
             * through the rest of the window. */
            if (target >= total)
                return 0;
        }
    }
    if (!first)
        return 0;
    /* Rounding left the first point a hair above the summed hazard, as in
     * s_failure_hour: it lies in the last hour with a hazard. */
    if (rng_uniform (r) * s_hour_hazard (self, c, last_positive)
        < s_hour_hazard_at (self, c, last_positive, scale, lt)) {
        *hour = last_positive;
        return 1;
    }
    return 0;
}

/* The sampler's draw; with thin, of the covered configuration. */
static int64_t s_sample (const damage_t *self, rng_t *r, uint64_t **buf, size_t *cap,
                         const s_thin_t *thin, char *err, size_t err_len)
{
    size_t n = 0;
    for (int k = 0; k < N_BANDS; k++) {
        uint32_t lo = self->band_start[k], hi = self->band_start[k + 1];
        if (lo == hi)
            continue;
        double q = ldexp (1.0, -k);
        double log1mq = log1p (-q); /* -inf for q = 1: every component is a trial */
        double i = (double) lo - 1.0;
        for (;;) {
            double skip = (k == 0) ? 0.0 : floor (log (rng_uniform (r)) / log1mq);
            i += skip + 1.0;
            if (i >= (double) hi)
                break;
            uint32_t c = self->by_band[(uint32_t) i];
            if (rng_uniform (r) * q >= self->p[c])
                continue;
            uint32_t hour;
            if (!thin)
                hour = s_failure_hour (self, c, r);
            else if (!s_thin_candidate (self, c, thin, r, &hour))
                continue;
            if (s_push (buf, cap, n++, (uint64_t) hour << 32 | self->edge[c]) != 0)
                return err_fail (err, err_len, "damage: out of memory for %zu failures", n);
        }
    }
    if (n > 1) /* qsort with a NULL array is undefined even for n = 0 */
        qsort (*buf, n, sizeof **buf, s_cmp_u64);
    return (int64_t) n;
}

int64_t damage_sample (const damage_t *self, rng_t *r, uint64_t **buf, size_t *cap,
                       char *err, size_t err_len)
{
    return s_sample (self, r, buf, cap, NULL, err, err_len);
}

/* ---- Covering samplers (parameter uncertainty) ------------------------ */

/* The damage parameters a distribution may be on, and in which direction
 * a larger value moves every component's hourly hazard: up for F and k_v
 * (theta_eff = theta / (F (1 + k_v v)) falls), down for theta and l_ref
 * (the span scale L / l_ref falls). Beta is not monotone and is never
 * uncertain (params.c). */
static const struct {
    int param;
    int dir;
} s_damage_params[] = {
    {PARAM_FRAGILITY_FACTOR, +1}, {PARAM_THETA_PRIMARY, -1}, {PARAM_THETA_LATERAL, -1},
    {PARAM_THETA_SECONDARY, -1},  {PARAM_THETA_SERVICE, -1}, {PARAM_K_V, +1},
    {PARAM_L_REF, -1},
};
#define N_DAMAGE_PARAMS (sizeof s_damage_params / sizeof s_damage_params[0])

/* The probabilities at which the covering levels sit: level k puts every
 * uncertain damage field at its quantile s_levels[k] on the side of more
 * failures (1 - s_levels[k] for the fields whose larger values fail
 * less). Half the episodes use level 0, the median; a draw beyond the last
 * (about one in 10^4 per field) gets a sampler of its own. */
static const double s_levels[] = {0.5, 0.9, 0.99, 0.999, 0.9999};
#define N_LEVELS ((int) (sizeof s_levels / sizeof s_levels[0]))

bool damage_uncertain (const config_t *cfg)
{
    for (size_t i = 0; i < N_DAMAGE_PARAMS; i++)
        if (cfg->dist[s_damage_params[i].param].kind != DIST_NONE)
            return true;
    return false;
}

int damage_cover_config (const config_t *base, const config_t *ep, config_t *cover)
{
    *cover = *ep;
    for (int k = 0; k < N_LEVELS; k++) {
        bool all = true;
        for (size_t i = 0; i < N_DAMAGE_PARAMS && all; i++) {
            int p = s_damage_params[i].param, dir = s_damage_params[i].dir;
            if (base->dist[p].kind == DIST_NONE)
                continue;
            double v = dist_quantile (&base->dist[p], dir > 0 ? s_levels[k] : 1.0 - s_levels[k]);
            double x = param_get (ep, p);
            all = dir > 0 ? x <= v : x >= v;
            param_set (cover, p, v);
        }
        if (all)
            return k;
    }
    *cover = *ep;
    return -1;
}

/* Whether every hourly hazard of cfg is at most the sampler's, component
 * by component: the same event, the same exposure and betas, and each
 * damage field on the side of fewer failures. */
bool damage_covers (const damage_t *self, const event_t *ev, const config_t *cfg)
{
    const config_t *b = &self->built;
    if (s_event_key (ev) != self->event_key || b->services_overhead != cfg->services_overhead)
        return false;
    for (int k = 0; k < KIND_COUNT; k++)
        if (s_dbits (b->kind[k].beta) != s_dbits (cfg->kind[k].beta)
            || !(cfg->kind[k].theta >= b->kind[k].theta))
            return false;
    return cfg->fragility_factor <= b->fragility_factor && cfg->k_v <= b->k_v
           && cfg->l_ref >= b->l_ref;
}

int64_t damage_sample_covered (const damage_t *self, const area_t *area, const config_t *cfg,
                               rng_t *r, uint64_t **buf, size_t *cap, char *err, size_t err_len)
{
    const s_thin_t thin = {.area = area, .cfg = cfg};
    return s_sample (self, r, buf, cap, &thin, err, err_len);
}

const float *damage_hour_max (const damage_t *self, uint32_t *n_hours)
{
    *n_hours = self->n_hours;
    return self->hour_max;
}

uint32_t damage_n_exposed (const damage_t *self)
{
    return self->n_comp;
}

double damage_expected_failures (const damage_t *self)
{
    return self->expected;
}

uint64_t damage_built_key (const damage_t *self)
{
    return self->key;
}
