/*
 * area.c - allocation and validation of the study area (see area.h).
 *
 * Validation is what lets the engine trust the area without re-checking on
 * its hot path: once area_validate returns 0, every index is in range and
 * the power graph is a forest of radial feeders.
 */
#include "area.h"
#include "errmsg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *s_kind_names[KIND_COUNT] = {"primary", "lateral", "secondary", "service"};

const char *comp_kind_name (int kind)
{
    if (kind < 0 || kind >= KIND_COUNT)
        return NULL;
    return s_kind_names[kind];
}

int comp_kind_from_name (const char *name)
{
    if (!name)
        return -1;
    for (int k = 0; k < KIND_COUNT; k++)
        if (strcmp (name, s_kind_names[k]) == 0)
            return k;
    return -1;
}

/* One array of the area to allocate: the address of its pointer field,
 * its element size and its length. */
typedef struct {
    void *ptr;
    size_t elem_size;
    size_t n;
} area_array_t;

#define AREA_ARRAY(field, len) {&self->field, sizeof *self->field, (len)}

/* Allocates zeroed arrays. calloc(0) may return NULL legitimately, so each
 * gets at least one element and NULL always means out of memory. Returns
 * 0, or -1 with the arrays allocated so far left in place for the caller's
 * cleanup. */
static int s_alloc_arrays (const area_array_t *a, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        void *p = calloc (a[i].n ? a[i].n : 1, a[i].elem_size);
        if (!p)
            return -1;
        memcpy (a[i].ptr, &p, sizeof p);
    }
    return 0;
}

area_t *area_new (uint32_t n_nodes, uint32_t n_edges, uint32_t n_feeders,
                  uint32_t n_customers, uint32_t n_patches, uint32_t n_depots)
{
    area_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->n_nodes = n_nodes;
    self->n_edges = n_edges;
    self->n_feeders = n_feeders;
    self->n_customers = n_customers;
    self->n_patches = n_patches;
    self->n_depots = n_depots;
    const area_array_t arrays[] = {
        AREA_ARRAY (node_x, n_nodes),          AREA_ARRAY (node_y, n_nodes),
        AREA_ARRAY (edge_from, n_edges),       AREA_ARRAY (edge_to, n_edges),
        AREA_ARRAY (edge_kind, n_edges),       AREA_ARRAY (edge_overhead, n_edges),
        AREA_ARRAY (edge_veg, n_edges),        AREA_ARRAY (edge_length, n_edges),
        AREA_ARRAY (edge_patch, n_edges),      AREA_ARRAY (edge_feeder, n_edges),
        AREA_ARRAY (feeder_root, n_feeders),   AREA_ARRAY (cust_x, n_customers),
        AREA_ARRAY (cust_y, n_customers),      AREA_ARRAY (cust_count, n_customers),
        AREA_ARRAY (cust_node, n_customers),   AREA_ARRAY (patch_box, (size_t) n_patches * 4),
        AREA_ARRAY (depot_x, n_depots),        AREA_ARRAY (depot_y, n_depots),
    };
    if (s_alloc_arrays (arrays, sizeof arrays / sizeof arrays[0]) != 0)
        area_destroy (&self);
    return self;
}

/* The sewer arrays are allocated together and freed together: a layer is
 * either fully present or absent, so sewer_x doubles as the "has a sewer
 * layer" flag. */
static void s_free_sewer (area_t *self)
{
    free (self->sewer_x);
    free (self->sewer_y);
    free (self->conduit_from);
    free (self->conduit_to);
    free (self->conduit_length);
    free (self->conduit_vert);
    free (self->vert_x);
    free (self->vert_y);
    free (self->pump_node);
    free (self->pump_power_node);
    self->sewer_x = self->sewer_y = NULL;
    self->conduit_from = self->conduit_to = NULL;
    self->conduit_length = NULL;
    self->conduit_vert = NULL;
    self->vert_x = self->vert_y = NULL;
    self->pump_node = self->pump_power_node = NULL;
    self->n_sewer_nodes = self->n_conduits = self->n_vertices = self->n_pumps = 0;
}

int area_add_sewer (area_t *self, uint32_t n_sewer_nodes, uint32_t n_conduits,
                    uint32_t n_vertices, uint32_t n_pumps)
{
    if (!self || self->sewer_x)
        return -1;
    if (n_conduits == UINT32_MAX)
        return -1;  /* the offsets array needs n_conduits + 1 slots */
    self->n_sewer_nodes = n_sewer_nodes;
    self->n_conduits = n_conduits;
    self->n_vertices = n_vertices;
    self->n_pumps = n_pumps;
    const area_array_t arrays[] = {
        AREA_ARRAY (sewer_x, n_sewer_nodes),   AREA_ARRAY (sewer_y, n_sewer_nodes),
        AREA_ARRAY (conduit_from, n_conduits), AREA_ARRAY (conduit_to, n_conduits),
        AREA_ARRAY (conduit_length, n_conduits),
        AREA_ARRAY (conduit_vert, (size_t) n_conduits + 1),
        AREA_ARRAY (vert_x, n_vertices),       AREA_ARRAY (vert_y, n_vertices),
        AREA_ARRAY (pump_node, n_pumps),       AREA_ARRAY (pump_power_node, n_pumps),
    };
    if (s_alloc_arrays (arrays, sizeof arrays / sizeof arrays[0]) == 0)
        return 0;
    s_free_sewer (self);
    return -1;
}

void area_destroy (area_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    area_t *self = *self_p;
    free (self->node_x);
    free (self->node_y);
    free (self->edge_from);
    free (self->edge_to);
    free (self->edge_kind);
    free (self->edge_overhead);
    free (self->edge_veg);
    free (self->edge_length);
    free (self->edge_patch);
    free (self->edge_feeder);
    free (self->feeder_root);
    free (self->cust_x);
    free (self->cust_y);
    free (self->cust_count);
    free (self->cust_node);
    free (self->patch_box);
    free (self->depot_x);
    free (self->depot_y);
    s_free_sewer (self);
    free (self);
    *self_p = NULL;
}

uint64_t area_total_customers (const area_t *self)
{
    uint64_t total = 0;
    if (!self)
        return 0;
    for (uint32_t i = 0; i < self->n_customers; i++)
        total += self->cust_count[i];
    return total;
}

/* Reachability is checked by walking each node up its unique incoming edge
 * to a root, memoising the root found; a walk that revisits a node of its own
 * path is a cycle. Iterative, so a long feeder cannot overflow the stack.
 * O(nodes + edges). */
static int s_check_tree (const area_t *self, char *err, size_t err_len)
{
    const uint32_t none = UINT32_MAX;
    int rc = -1;
    uint32_t *in_edge = malloc ((self->n_nodes ? self->n_nodes : 1) * sizeof *in_edge);
    uint32_t *root_of = malloc ((self->n_nodes ? self->n_nodes : 1) * sizeof *root_of);
    uint32_t *path = malloc ((self->n_nodes ? self->n_nodes : 1) * sizeof *path);
    if (!in_edge || !root_of || !path) {
        err_set (err, err_len, "area: out of memory validating %u nodes", self->n_nodes);
        goto done;
    }
    for (uint32_t n = 0; n < self->n_nodes; n++) {
        in_edge[n] = none;
        root_of[n] = none;
    }
    for (uint32_t e = 0; e < self->n_edges; e++) {
        uint32_t to = self->edge_to[e];
        if (in_edge[to] != none) {
            err_set (err, err_len,
                     "area: node %u has two incoming edges (%u and %u); the graph is not radial",
                     to, in_edge[to], e);
            goto done;
        }
        in_edge[to] = e;
    }
    for (uint32_t f = 0; f < self->n_feeders; f++) {
        uint32_t r = self->feeder_root[f];
        if (in_edge[r] != none) {
            err_set (err, err_len, "area: feeder %u root node %u has incoming edge %u",
                     f, r, in_edge[r]);
            goto done;
        }
        if (root_of[r] != none) {
            err_set (err, err_len, "area: node %u is the root of feeders %u and %u",
                     r, root_of[r], f);
            goto done;
        }
        root_of[r] = f;
    }
    /* A second marker distinguishes "on the current path" from "resolved". */
    const uint32_t on_path = UINT32_MAX - 1;
    for (uint32_t n = 0; n < self->n_nodes; n++) {
        uint32_t len = 0, cur = n, found = none;
        while (root_of[cur] == none) {
            if (in_edge[cur] == none) {
                err_set (err, err_len,
                         "area: node %u is not reachable from any feeder root "
                         "(node %u has no incoming edge and is not a root)", n, cur);
                goto done;
            }
            root_of[cur] = on_path;
            path[len++] = cur;
            cur = self->edge_from[in_edge[cur]];
        }
        if (root_of[cur] == on_path) {
            err_set (err, err_len, "area: node %u lies on a cycle; the graph is not radial", cur);
            goto done;
        }
        found = root_of[cur];
        for (uint32_t i = 0; i < len; i++)
            root_of[path[i]] = found;
    }
    rc = 0;
done:
    free (in_edge);
    free (root_of);
    free (path);
    return rc;
}

/* The sewer layer's invariants. Offsets are checked before any vertex is
 * read, so a blob with corrupt offsets is refused instead of read out of
 * bounds. Cycles in the conduit graph are allowed: the flood front walks it
 * breadth-first and imported networks do have loops. A conduit's stored
 * length is not compared with its polyline, because imported lengths are
 * surveyed along the pipe and may legitimately differ. */
static int s_check_sewer (const area_t *self, char *err, size_t err_len)
{
    if (!self->sewer_x) {
        if (self->n_sewer_nodes || self->n_conduits || self->n_vertices || self->n_pumps)
            return err_fail (err, err_len,
                             "area: sewer counts are set but the sewer layer is not allocated");
        return 0;
    }
    for (uint32_t n = 0; n < self->n_sewer_nodes; n++)
        if (!isfinite (self->sewer_x[n]) || !isfinite (self->sewer_y[n]))
            return err_fail (err, err_len, "area: sewer node %u has a non-finite coordinate", n);
    if (self->conduit_vert[0] != 0)
        return err_fail (err, err_len, "area: conduit vertex offsets must start at 0, got %u",
                         self->conduit_vert[0]);
    if (self->conduit_vert[self->n_conduits] != self->n_vertices)
        return err_fail (err, err_len,
                         "area: conduit vertex offsets must end at the vertex count %u, got %u",
                         self->n_vertices, self->conduit_vert[self->n_conduits]);
    for (uint32_t c = 0; c < self->n_conduits; c++) {
        uint32_t v0 = self->conduit_vert[c], v1 = self->conduit_vert[c + 1];
        if (v1 < v0 || v1 > self->n_vertices)
            return err_fail (err, err_len,
                             "area: conduit %u vertex offsets %u..%u are not monotone "
                             "within %u vertices",
                             c, v0, v1, self->n_vertices);
        if (v1 - v0 < 2)
            return err_fail (err, err_len, "area: conduit %u has %u vertices, needs at least 2",
                             c, v1 - v0);
        if (self->conduit_from[c] >= self->n_sewer_nodes
            || self->conduit_to[c] >= self->n_sewer_nodes) {
            return err_fail (err, err_len,
                             "area: conduit %u references sewer node %u/%u, only %u sewer nodes",
                             c, self->conduit_from[c], self->conduit_to[c], self->n_sewer_nodes);
        }
        if (self->conduit_from[c] == self->conduit_to[c])
            return err_fail (err, err_len, "area: conduit %u is a self-loop on sewer node %u",
                             c, self->conduit_from[c]);
        if (!(self->conduit_length[c] > 0.0) || !isfinite (self->conduit_length[c]))
            return err_fail (err, err_len,
                             "area: conduit %u length must be a finite value > 0, got %g",
                             c, self->conduit_length[c]);
        for (uint32_t v = v0; v < v1; v++)
            if (!isfinite (self->vert_x[v]) || !isfinite (self->vert_y[v]))
                return err_fail (err, err_len,
                                 "area: conduit %u vertex %u has a non-finite coordinate",
                                 c, v - v0);
    }
    for (uint32_t p = 0; p < self->n_pumps; p++) {
        if (self->pump_node[p] >= self->n_sewer_nodes)
            return err_fail (err, err_len,
                             "area: pump %u on sewer node %u out of range (%u sewer nodes)",
                             p, self->pump_node[p], self->n_sewer_nodes);
        if (self->pump_power_node[p] >= self->n_nodes)
            return err_fail (err, err_len, "area: pump %u power node %u out of range (%u nodes)",
                             p, self->pump_power_node[p], self->n_nodes);
    }
    return 0;
}

int area_validate (const area_t *self, char *err, size_t err_len)
{
    if (!self)
        return err_fail (err, err_len, "area: NULL area");
    for (uint32_t n = 0; n < self->n_nodes; n++)
        if (!isfinite (self->node_x[n]) || !isfinite (self->node_y[n]))
            return err_fail (err, err_len, "area: node %u has a non-finite coordinate", n);
    for (uint32_t e = 0; e < self->n_edges; e++) {
        if (self->edge_from[e] >= self->n_nodes || self->edge_to[e] >= self->n_nodes)
            return err_fail (err, err_len, "area: edge %u references node %u/%u, only %u nodes",
                             e, self->edge_from[e], self->edge_to[e], self->n_nodes);
        if (self->edge_from[e] == self->edge_to[e])
            return err_fail (err, err_len,
                             "area: edge %u is a self-loop on node %u", e, self->edge_to[e]);
        if (self->edge_kind[e] >= KIND_COUNT)
            return err_fail (err, err_len,
                             "area: edge %u has unknown kind %u", e, self->edge_kind[e]);
        if (self->edge_overhead[e] > 1)
            return err_fail (err, err_len, "area: edge %u overhead flag must be 0 or 1, got %u",
                             e, self->edge_overhead[e]);
        if (!(self->edge_veg[e] >= 0.0f && self->edge_veg[e] <= 1.0f))
            return err_fail (err, err_len,
                             "area: edge %u vegetation exposure must be in [0,1], got %g",
                             e, (double) self->edge_veg[e]);
        if (!(self->edge_length[e] >= 0.0) || !isfinite (self->edge_length[e]))
            return err_fail (err, err_len,
                             "area: edge %u length must be a finite value >= 0, got %g",
                             e, self->edge_length[e]);
        if (self->edge_patch[e] >= self->n_patches)
            return err_fail (err, err_len, "area: edge %u patch %u out of range (%u patches)",
                             e, self->edge_patch[e], self->n_patches);
        if (self->edge_feeder[e] >= self->n_feeders)
            return err_fail (err, err_len, "area: edge %u feeder %u out of range (%u feeders)",
                             e, self->edge_feeder[e], self->n_feeders);
    }
    for (uint32_t f = 0; f < self->n_feeders; f++)
        if (self->feeder_root[f] >= self->n_nodes)
            return err_fail (err, err_len, "area: feeder %u root node %u out of range (%u nodes)",
                             f, self->feeder_root[f], self->n_nodes);
    for (uint32_t c = 0; c < self->n_customers; c++) {
        if (self->cust_node[c] >= self->n_nodes)
            return err_fail (err, err_len, "area: customer %u on node %u out of range (%u nodes)",
                             c, self->cust_node[c], self->n_nodes);
        if (!isfinite (self->cust_x[c]) || !isfinite (self->cust_y[c]))
            return err_fail (err, err_len, "area: customer %u has a non-finite coordinate", c);
    }
    for (uint32_t p = 0; p < self->n_patches; p++) {
        const double *b = self->patch_box + 4 * (size_t) p;
        if (!(b[0] < b[2]) || !(b[1] < b[3]))
            return err_fail (err, err_len,
                             "area: patch %u box must have x0 < x1 and y0 < y1, "
                             "got (%g,%g)-(%g,%g)",
                             p, b[0], b[1], b[2], b[3]);
    }
    for (uint32_t d = 0; d < self->n_depots; d++)
        if (!isfinite (self->depot_x[d]) || !isfinite (self->depot_y[d]))
            return err_fail (err, err_len, "area: depot %u has a non-finite coordinate", d);
    if (s_check_sewer (self, err, err_len) != 0)
        return -1;
    return s_check_tree (self, err, err_len);
}

void area_drop_sewer (area_t *self)
{
    s_free_sewer (self);
}
