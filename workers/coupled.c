/*
 * coupled.c - the coupled power-flooding part of a worker's episode (see
 * coupled.h). It glues three things that already exist: the power engine's
 * node outages, the flood layer (flood.c) and the wire's EpisodeResult. The
 * flood draws come from their own stream, so a coupled configuration sees
 * exactly the failures and repairs of its power-only twin (MODEL.md 10).
 */
#include "coupled.h"

#include "errmsg.h"
#include "flood.h"
#include "rng.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct coupled_t {
    const area_t *area;
    flood_t *flood;
    uint32_t n_pumps;
    interval_t **iv;      /* per pump, grown by engine_node_outages */
    uint32_t *n_iv;
    size_t *cap;
    flood_result_t res;
};

void coupled_destroy (coupled_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    coupled_t *self = *self_p;
    flood_destroy (&self->flood);
    for (uint32_t p = 0; self->iv && p < self->n_pumps; p++)
        free (self->iv[p]);
    free (self->iv);
    free (self->n_iv);
    free (self->cap);
    flood_result_free (&self->res);
    free (self);
    *self_p = NULL;
}

coupled_t *coupled_new (const area_t *area, char *err, size_t err_len)
{
    if (!area) {
        err_set (err, err_len, "coupled: no study area");
        return NULL;
    }
    if (area->n_pumps == 0) {
        err_set (err, err_len,
                 "coupled: area %s has no sewer pumps, so a coupled configuration cannot run",
                 area->name);
        return NULL;
    }
    coupled_t *self = calloc (1, sizeof *self);
    if (!self) {
        err_set (err, err_len, "coupled: out of memory");
        return NULL;
    }
    self->area = area;
    self->n_pumps = area->n_pumps;
    self->iv = calloc (area->n_pumps, sizeof *self->iv);
    self->n_iv = calloc (area->n_pumps, sizeof *self->n_iv);
    self->cap = calloc (area->n_pumps, sizeof *self->cap);
    if (!self->iv || !self->n_iv || !self->cap) {
        err_set (err, err_len, "coupled: out of memory");
        coupled_destroy (&self);
        return NULL;
    }
    self->flood = flood_new (area, err, err_len);
    if (!self->flood)
        coupled_destroy (&self);
    return self;
}

void coupled_result_free (Resil__EpisodeResult *r)
{
    if (!r)
        return;
    free (r->flood_peak_wkb.data);
    free (r->flooded_customers);
    r->has_flood = 0;
    r->flood_cust_peak = r->flood_persistence_h = r->flood_cust_auc = 0;
    r->flood_area_peak_m2 = r->flood_area_auc_m2h = 0;
    r->flood_peak_hour = 0;
    r->flood_peak_wkb.data = NULL;
    r->flood_peak_wkb.len = 0;
    r->flooded_customers = NULL;
    r->n_flooded_customers = 0;
}

int coupled_run (coupled_t *self, const engine_t *eng, const config_t *cfg,
                 uint64_t study_seed, const char *event_name, uint32_t episode,
                 Resil__EpisodeResult *r, char *err, size_t err_len)
{
    if (!self || !eng || !cfg || !event_name || !r)
        return err_fail (err, err_len, "coupled_run: missing argument");
    coupled_result_free (r);
    if (engine_node_outages (eng, self->area->pump_power_node, self->n_pumps, self->iv,
                             self->n_iv, self->cap, err, err_len) != 0)
        return -1;
    rng_t rng;
    rng_seed (&rng, study_seed, event_name, episode, RNG_STREAM_FLOOD);
    flood_result_t *f = &self->res;
    if (flood_run (self->flood, cfg, (const interval_t *const *) self->iv, self->n_iv, &rng, f,
                   err, err_len) != 0)
        return -1;
    if (f->peak_wkb_len > 0) {
        r->flood_peak_wkb.data = malloc (f->peak_wkb_len);
        if (!r->flood_peak_wkb.data)
            goto oom;
        memcpy (r->flood_peak_wkb.data, f->peak_wkb, f->peak_wkb_len);
        r->flood_peak_wkb.len = f->peak_wkb_len;
    }
    if (f->n_flooded > 0) {
        r->flooded_customers = malloc ((size_t) f->n_flooded * sizeof (uint32_t));
        if (!r->flooded_customers)
            goto oom;
        memcpy (r->flooded_customers, f->flooded, (size_t) f->n_flooded * sizeof (uint32_t));
        r->n_flooded_customers = f->n_flooded;
    }
    r->has_flood = 1;
    r->flood_cust_peak = f->cust_peak;
    r->flood_persistence_h = f->persistence_h;
    r->flood_cust_auc = f->cust_auc;
    r->flood_area_peak_m2 = f->area_peak_m2;
    r->flood_area_auc_m2h = f->area_auc_m2h;
    r->flood_peak_hour = f->peak_hour;
    return 0;
oom:
    coupled_result_free (r);
    return err_fail (err, err_len, "coupled: out of memory copying the flood result of episode %u",
                     episode);
}
