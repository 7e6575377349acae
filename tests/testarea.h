/*
 * testarea.h - hand-built inputs more than one test program uses: the
 * two-feeder tree area the engine and flood tests run outages on, and the
 * common skeleton of a hand-built study for the database tests.
 *
 * Header-only on purpose, like testutil.h: each test program is one
 * translation unit, and an input built in plain sight keeps every expected
 * value traceable to the lines that make it.
 */
#ifndef RESIL_TESTAREA_H
#define RESIL_TESTAREA_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "area.h"
#include "study.h"

/* Two feeders (roots at x = 0 and 5000 m); each a chain of 4 primary spans
 * of 400 m eastwards, a lateral 300 m north off every primary node and two
 * services per lateral, each service feeding one premise of 1-3 customers.
 * Lengths vary from 30 m to 600 m and vegetation from 0 to 1, so that the
 * components' p_c fall into many different power-of-two bands and failures
 * nest. Edges alternate between two patches; depot 0 stands at
 * (2500, -500) and, when n_depots is 2, depot 1 at (7000, 500). Caller owns
 * the area (area_destroy). */
static inline area_t *ta_tree_area (uint32_t n_depots)
{
    const uint32_t per_feeder = 4 * (1 + 1 + 2); /* edges */
    const uint32_t ne = 2 * per_feeder, nn = ne + 2;
    area_t *a = area_new (nn, ne, 2, 2 * 8, 2, n_depots);
    uint32_t node = 0, edge = 0, cust = 0;
    for (uint32_t f = 0; f < 2; f++) {
        uint32_t root = node++;
        a->feeder_root[f] = root;
        a->node_x[root] = f * 5000.0;
        uint32_t prev = root;
        for (uint32_t i = 0; i < 4; i++) {
            uint32_t pn = node++;
            a->node_x[pn] = a->node_x[prev] + 400.0;
            a->node_y[pn] = 0.0;
            uint32_t e = edge++;
            a->edge_from[e] = prev;
            a->edge_to[e] = pn;
            a->edge_kind[e] = KIND_PRIMARY;
            prev = pn;
            uint32_t ln = node++;
            a->node_x[ln] = a->node_x[pn];
            a->node_y[ln] = 300.0;
            e = edge++;
            a->edge_from[e] = pn;
            a->edge_to[e] = ln;
            a->edge_kind[e] = KIND_LATERAL;
            for (uint32_t s = 0; s < 2; s++) {
                uint32_t sn = node++;
                a->node_x[sn] = a->node_x[ln] + (s ? 30.0 : -30.0);
                a->node_y[sn] = 330.0;
                e = edge++;
                a->edge_from[e] = ln;
                a->edge_to[e] = sn;
                a->edge_kind[e] = KIND_SERVICE;
                a->cust_node[cust] = sn;
                a->cust_x[cust] = a->node_x[sn];
                a->cust_y[cust] = a->node_y[sn];
                a->cust_count[cust] = 1 + (cust % 3);
                cust++;
            }
        }
    }
    for (uint32_t e = 0; e < ne; e++) {
        a->edge_overhead[e] = 1;
        a->edge_length[e] = 30.0 + (double) ((e * 97) % 571);
        a->edge_veg[e] = (float) ((e % 5) * 0.25);
        a->edge_feeder[e] = e / per_feeder;
        a->edge_patch[e] = e % 2;
    }
    a->patch_box[0] = 0; a->patch_box[1] = -1000; a->patch_box[2] = 3000; a->patch_box[3] = 1000;
    a->patch_box[4] = 3000; a->patch_box[5] = -1000; a->patch_box[6] = 9000; a->patch_box[7] = 1000;
    a->depot_x[0] = 2500.0;
    a->depot_y[0] = -500.0;
    if (n_depots > 1) {
        a->depot_x[1] = 7000.0;
        a->depot_y[1] = 500.0;
    }
    return a;
}

/* A study over the synthetic "tiny" area source with n_configs default
 * configurations and MODEL.md's ladder tolerance of 0.05: what the
 * database tests' hand-built studies share; each then sets what it varies
 * (config names, crews, flood). Caller owns the configs (study_clear). */
static inline void ta_study_init (study_t *s, const char *name, const char *id, uint64_t seed,
                                  uint32_t episodes, uint32_t unit_episodes, uint32_t n_configs)
{
    memset (s, 0, sizeof *s);
    snprintf (s->name, sizeof s->name, "%s", name);
    snprintf (s->id, sizeof s->id, "%s", id);
    s->seed = seed;
    s->episodes = episodes;
    s->unit_episodes = unit_episodes;
    snprintf (s->area_source.generator, sizeof s->area_source.generator, "synthetic");
    snprintf (s->area_source.preset, sizeof s->area_source.preset, "tiny");
    s->n_configs = n_configs;
    s->configs = calloc (n_configs, sizeof *s->configs);
    for (uint32_t i = 0; i < n_configs; i++)
        config_defaults (&s->configs[i]);
    s->ladder_tolerance = 0.05;
}

#endif
