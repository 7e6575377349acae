/*
 * outage.h - which customers are out given the failed, unrepaired
 * components of a radial tree (MODEL.md section 4).
 *
 * Two layers:
 *   outage_tree_t - per study area, built once: each node's incoming edge,
 *       the edges in DFS preorder with their Euler intervals, and each
 *       edge's subtree customer count.
 *   outage_t - per episode: the forest of the episode's failed components
 *       (parent = nearest failed ancestor in the power tree) and, for each
 *       active (failed, unrepaired) component, val = the customers it would
 *       restore if it were the only active component on its path. A failure
 *       or a repair walks forest parents up to the nearest active ancestor,
 *       so its cost is the forest depth, never the size of the area.
 *
 * Components of an episode are named by local index 0..n-1, the positions
 * in the edge list given to outage_reset.
 */
#ifndef RESIL_OUTAGE_H
#define RESIL_OUTAGE_H

#include "area.h"
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define OUTAGE_NONE UINT32_MAX

typedef struct {
    uint32_t n_nodes, n_edges;
    uint32_t *node_in_edge; /* incoming edge of each node, OUTAGE_NONE at roots */
    uint32_t *tin, *tout;   /* edge d is below edge e iff tin[e] < tin[d] < tout[e] */
    uint64_t *sub_cust;     /* customers on edge_to[e] and below it */
    uint64_t total_customers;
} outage_tree_t;

/* Builds the per-area tree data. The area must be valid (area_validate);
 * returns NULL with a message in err otherwise or on allocation failure.
 * Caller owns the result; it does not keep a pointer to the area. */
outage_tree_t *outage_tree_new (const area_t *area, char *err, size_t err_len);
void outage_tree_destroy (outage_tree_t **self_p);

typedef struct outage_t outage_t;

/* Allocates per-episode state over a tree, which it borrows (the tree must
 * outlive it). Returns NULL on allocation failure. Caller owns the result. */
outage_t *outage_new (const outage_tree_t *tree);
void outage_destroy (outage_t **self_p);

/* Starts an episode whose components that will fail are edges[0..n-1]
 * (none is active yet; customers out = 0). Builds the failure forest in
 * O(n log n). The edge list is copied. Returns -1 with a message in err on
 * an edge out of range, a duplicate, or allocation failure. */
int outage_reset (outage_t *self, uint32_t n, const uint32_t *edges,
                  char *err, size_t err_len);

/* Component i fails now (it must not have failed before in the episode). */
void outage_fail (outage_t *self, uint32_t i);
/* Component i, active, is repaired now. */
void outage_repair (outage_t *self, uint32_t i);

/* Customers whose path to their substation crosses an active component. */
uint64_t outage_customers_out (const outage_t *self);
/* Customers that repairing i would restore now: val[i] when i is active and
 * no active component lies above it, else 0. O(forest depth). */
uint64_t outage_criticality (const outage_t *self, uint32_t i);
/* Whether i is active (failed and not yet repaired). */
bool outage_is_active (const outage_t *self, uint32_t i);
/* Forest parent of i (nearest ancestor among the episode's components),
 * OUTAGE_NONE when there is none. */
uint32_t outage_forest_parent (const outage_t *self, uint32_t i);

#endif
