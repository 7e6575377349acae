/*
 * area.h - the study area a worker simulates on: a radial power graph,
 * customers, weather patches and crew depots (MODEL.md section 1).
 *
 * The layout is struct-of-arrays so that a city area (hundreds of thousands
 * of components) is a handful of allocations and maps 1:1 onto the Area
 * protobuf message. Node 0..n_nodes-1, edge 0..n_edges-1 and so on are the
 * stable ids used everywhere else (database rows, results).
 *
 * Invariants a valid area holds (area_validate checks them):
 *   - every edge goes from its upstream node (edge_from) to its downstream
 *     node (edge_to); every node has at most one incoming edge; the feeder
 *     roots have none; every node is reachable from exactly one root;
 *   - customers sit on nodes; patches are axis-aligned boxes; every edge's
 *     edge_patch is a valid patch index;
 *   - sewer (when present): conduit ends and pump nodes are valid sewer
 *     nodes, every conduit has at least two vertices and a positive length,
 *     every pump_power_node is a valid power node.
 */
#ifndef RESIL_AREA_H
#define RESIL_AREA_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef enum {
    KIND_PRIMARY = 0,
    KIND_LATERAL = 1,
    KIND_SECONDARY = 2,
    KIND_SERVICE = 3,
    KIND_COUNT = 4
} comp_kind_t;

/* Name of a kind as used in JSON and SQL ("primary", ...); NULL if out of range. */
const char *comp_kind_name (int kind);
/* Kind from its name; -1 when unknown. */
int comp_kind_from_name (const char *name);

typedef struct {
    char name[64];
    int32_t srid;

    uint32_t n_nodes;
    double *node_x, *node_y;

    uint32_t n_edges;
    uint32_t *edge_from, *edge_to;
    uint8_t *edge_kind;     /* comp_kind_t */
    uint8_t *edge_overhead; /* 1 overhead, 0 underground, as imported/generated */
    float *edge_veg;        /* vegetation exposure v in [0,1] */
    double *edge_length;    /* metres */
    uint32_t *edge_patch;
    uint32_t *edge_feeder;

    uint32_t n_feeders;
    uint32_t *feeder_root; /* root node of each feeder */

    uint32_t n_customers;
    double *cust_x, *cust_y;
    uint32_t *cust_count;
    uint32_t *cust_node;

    uint32_t n_patches;
    double *patch_box; /* 4 per patch: x0, y0, x1, y1 */

    uint32_t n_depots;
    double *depot_x, *depot_y;

    /* Sewer layer (MODEL.md sections 1 and 7). All counts are 0 and all
     * pointers NULL when the area has none; area_add_sewer allocates it. */
    uint32_t n_sewer_nodes;            /* junctions, outfalls, wet wells */
    double *sewer_x, *sewer_y;
    uint32_t n_conduits;
    uint32_t *conduit_from, *conduit_to; /* upstream -> downstream sewer node */
    double *conduit_length;            /* metres, along the polyline */
    uint32_t *conduit_vert;            /* n_conduits + 1 offsets into vert_x / vert_y */
    uint32_t n_vertices;
    double *vert_x, *vert_y;           /* polyline vertices, both endpoints included */
    uint32_t n_pumps;
    uint32_t *pump_node;               /* sewer node of the pump (its wet well) */
    uint32_t *pump_power_node;         /* power-graph bus that feeds it */
} area_t;

/* Allocates an area with room for the given counts, all arrays zeroed.
 * Returns NULL on allocation failure. Caller owns the result. */
area_t *area_new (uint32_t n_nodes, uint32_t n_edges, uint32_t n_feeders,
                  uint32_t n_customers, uint32_t n_patches, uint32_t n_depots);

/* Allocates the sewer layer of an area that has none (arrays zeroed; the
 * caller fills them, conduit_vert[n_conduits] = n_vertices). 0, or -1 when
 * out of memory or the area already has a sewer layer. */
int area_add_sewer (area_t *self, uint32_t n_sewer_nodes, uint32_t n_conduits,
                    uint32_t n_vertices, uint32_t n_pumps);

/* Frees the area and sets *self_p to NULL. Safe on NULL. */
void area_destroy (area_t **self_p);

/* Checks the invariants above. Returns 0, or -1 with a message naming the
 * first offending element written to err (err_len bytes). */
int area_validate (const area_t *self, char *err, size_t err_len);

/* Total customers (sum of cust_count). */
uint64_t area_total_customers (const area_t *self);

/* Removes the area's sewer layer (frees the arrays area_add_sewer
 * allocated, zeroes its counts), so that an importer can attach a new one.
 * Safe on an area without one. */
void area_drop_sewer (area_t *self);

#endif
