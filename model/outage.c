/*
 * outage.c - customers out on a radial tree under failures (see outage.h).
 *
 * Per episode, every forest node i (active or not) carries cov[i] = the
 * customers below i already cut off by its topmost active descendants, so an
 * active component's val is sub_cust - cov. When i fails, the customers it
 * newly cuts off, val[i], are added to cov of each forest ancestor up to and
 * including the nearest active one A (whose val therefore drops by val[i]);
 * with no active ancestor they are added to the customers-out total instead.
 * A repair undoes exactly that. Both walks stop at A, so they cost the
 * number of inactive failed components between i and A.
 */
#include "outage.h"
#include "errmsg.h"
#include "vec.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* outage_tree_new's scratch: each node's children in CSR form
 * (child_list[child_start[n] .. child_start[n + 1] - 1]), the DFS stack and
 * preorder, and the customers on each node. */
typedef struct {
    uint32_t *child_start, *child_list, *stack, *order;
    uint64_t *node_cust;
} tree_scratch_t;

static void s_scratch_free (tree_scratch_t *w)
{
    free (w->child_start);
    free (w->child_list);
    free (w->stack);
    free (w->order);
    free (w->node_cust);
}

/* Each node's incoming edge (refusing a node with two) and the children of
 * each node in edge id order, so the DFS and hence the Euler intervals are
 * a deterministic function of the area. */
static int s_tree_children (outage_tree_t *self, const area_t *area, tree_scratch_t *w,
                            char *err, size_t err_len)
{
    uint32_t nn = area->n_nodes, ne = area->n_edges;
    for (uint32_t n = 0; n < nn; n++)
        self->node_in_edge[n] = OUTAGE_NONE;
    for (uint32_t e = 0; e < ne; e++) {
        if (area->edge_from[e] >= nn || area->edge_to[e] >= nn
            || self->node_in_edge[area->edge_to[e]] != OUTAGE_NONE)
            return err_fail (err, err_len,
                             "outage: edge %u breaks the radial tree (validate the area)", e);
        self->node_in_edge[area->edge_to[e]] = e;
        w->child_start[area->edge_from[e] + 1]++;
    }
    for (uint32_t n = 0; n < nn; n++)
        w->child_start[n + 1] += w->child_start[n];
    for (uint32_t e = 0; e < ne; e++) {
        uint32_t from = area->edge_from[e];
        w->child_list[w->child_start[from]++] = e;
    }
    /* child_start[n] now holds the end of n's range; shift back. */
    for (uint32_t n = nn; n > 0; n--)
        w->child_start[n] = w->child_start[n - 1];
    w->child_start[0] = 0;
    return 0;
}

/* Customers per node, and their total. */
static int s_tree_customers (outage_tree_t *self, const area_t *area, tree_scratch_t *w,
                             char *err, size_t err_len)
{
    for (uint32_t c = 0; c < area->n_customers; c++) {
        if (area->cust_node[c] >= area->n_nodes)
            return err_fail (err, err_len, "outage: customer %u on node %u out of range",
                             c, area->cust_node[c]);
        w->node_cust[area->cust_node[c]] += area->cust_count[c];
        self->total_customers += area->cust_count[c];
    }
    return 0;
}

/* Iterative preorder DFS from each feeder root over edges: every edge's
 * entry time and the preorder itself. */
static int s_tree_preorder (outage_tree_t *self, const area_t *area, tree_scratch_t *w,
                            char *err, size_t err_len)
{
    uint32_t nn = area->n_nodes, ne = area->n_edges, pos = 0;
    const uint32_t *cs = w->child_start, *cl = w->child_list;
    for (uint32_t f = 0; f < area->n_feeders; f++) {
        uint32_t root = area->feeder_root[f];
        if (root >= nn || self->node_in_edge[root] != OUTAGE_NONE)
            return err_fail (err, err_len, "outage: feeder %u root %u is not a tree root",
                             f, root);
        uint32_t sp = 0;
        for (uint32_t k = cs[root + 1]; k > cs[root]; k--)
            w->stack[sp++] = cl[k - 1];
        while (sp > 0) {
            uint32_t e = w->stack[--sp];
            if (pos >= ne)
                return err_fail (err, err_len,
                                 "outage: edge %u visited twice; the graph is not a tree", e);
            self->tin[e] = pos;
            self->tout[e] = pos + 1;
            w->order[pos++] = e;
            uint32_t to = area->edge_to[e];
            for (uint32_t k = cs[to + 1]; k > cs[to]; k--)
                w->stack[sp++] = cl[k - 1];
        }
    }
    if (pos != ne)
        return err_fail (err, err_len,
                         "outage: %u of %u edges are not reachable from a feeder root",
                         ne - pos, ne);
    return 0;
}

/* Subtree customers and Euler exit times: reverse preorder visits every
 * edge after all of its descendants. */
static void s_tree_subtrees (outage_tree_t *self, const area_t *area, const tree_scratch_t *w)
{
    for (uint32_t i = area->n_edges; i > 0; i--) {
        uint32_t e = w->order[i - 1];
        self->sub_cust[e] += w->node_cust[area->edge_to[e]];
        uint32_t pe = self->node_in_edge[area->edge_from[e]];
        if (pe != OUTAGE_NONE) {
            self->sub_cust[pe] += self->sub_cust[e];
            if (self->tout[pe] < self->tout[e])
                self->tout[pe] = self->tout[e];
        }
    }
}

outage_tree_t *outage_tree_new (const area_t *area, char *err, size_t err_len)
{
    outage_tree_t *self = calloc (1, sizeof *self);
    tree_scratch_t w = {0};
    uint32_t nn = area->n_nodes, ne = area->n_edges;
    if (self) {
        self->n_nodes = nn;
        self->n_edges = ne;
        self->node_in_edge = malloc ((nn ? nn : 1) * sizeof (uint32_t));
        self->tin = malloc ((ne ? ne : 1) * sizeof (uint32_t));
        self->tout = malloc ((ne ? ne : 1) * sizeof (uint32_t));
        self->sub_cust = calloc (ne ? ne : 1, sizeof (uint64_t));
    }
    w.child_start = calloc ((size_t) nn + 1, sizeof (uint32_t));
    w.child_list = malloc ((ne ? ne : 1) * sizeof (uint32_t));
    w.stack = malloc (((size_t) ne + 1) * sizeof (uint32_t));
    w.order = malloc ((ne ? ne : 1) * sizeof (uint32_t));
    w.node_cust = calloc (nn ? nn : 1, sizeof (uint64_t));
    if (!self || !self->node_in_edge || !self->tin || !self->tout || !self->sub_cust
        || !w.child_start || !w.child_list || !w.stack || !w.order || !w.node_cust) {
        err_set (err, err_len, "outage: out of memory building the tree");
        goto fail;
    }
    if (s_tree_children (self, area, &w, err, err_len) != 0
        || s_tree_customers (self, area, &w, err, err_len) != 0
        || s_tree_preorder (self, area, &w, err, err_len) != 0)
        goto fail;
    s_tree_subtrees (self, area, &w);
    s_scratch_free (&w);
    return self;
fail:
    s_scratch_free (&w);
    outage_tree_destroy (&self);
    return NULL;
}

void outage_tree_destroy (outage_tree_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    outage_tree_t *self = *self_p;
    free (self->node_in_edge);
    free (self->tin);
    free (self->tout);
    free (self->sub_cust);
    free (self);
    *self_p = NULL;
}

struct outage_t {
    const outage_tree_t *tree;
    uint32_t n;
    size_t cap;
    uint32_t *edge;    /* edge id of local component i */
    uint32_t *parent;  /* forest parent, OUTAGE_NONE at forest roots */
    uint8_t *active;
    uint64_t *cov;     /* customers below i cut off by its topmost active descendants */
    uint64_t *key;     /* scratch for the sort: tin << 32 | i */
    uint32_t *stack;
    uint64_t out;
};

outage_t *outage_new (const outage_tree_t *tree)
{
    outage_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->tree = tree;
    return self;
}

void outage_destroy (outage_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    outage_t *self = *self_p;
    free (self->edge);
    free (self->parent);
    free (self->active);
    free (self->cov);
    free (self->key);
    free (self->stack);
    free (self);
    *self_p = NULL;
}

static int s_cmp_u64 (const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *) a, y = *(const uint64_t *) b;
    return (x > y) - (x < y);
}

static int s_grow (outage_t *self, uint32_t n)
{
    const vec_item_t arrays[] = {
        VEC_ITEM (self->edge), VEC_ITEM (self->parent), VEC_ITEM (self->active),
        VEC_ITEM (self->cov), VEC_ITEM (self->key), VEC_ITEM (self->stack),
    };
    return vec_reserve_all (&self->cap, n, arrays, sizeof arrays / sizeof arrays[0]);
}

int outage_reset (outage_t *self, uint32_t n, const uint32_t *edges, char *err, size_t err_len)
{
    const outage_tree_t *t = self->tree;
    self->n = 0;
    self->out = 0;
    if (s_grow (self, n) != 0)
        return err_fail (err, err_len, "outage: out of memory for %u failed components", n);
    for (uint32_t i = 0; i < n; i++) {
        if (edges[i] >= t->n_edges)
            return err_fail (err, err_len, "outage: failed edge %u out of range (%u edges)",
                             edges[i], t->n_edges);
        self->edge[i] = edges[i];
        self->active[i] = 0;
        self->cov[i] = 0;
        self->key[i] = (uint64_t) t->tin[edges[i]] << 32 | i;
    }
    /* In preorder, a component's nearest failed ancestor is the deepest
     * stack entry whose Euler interval still contains it. */
    if (n > 1) /* qsort with a NULL array is undefined even for n = 0 */
        qsort (self->key, n, sizeof *self->key, s_cmp_u64);
    uint32_t sp = 0;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t i = (uint32_t) (self->key[k] & 0xffffffffu);
        uint32_t tin = (uint32_t) (self->key[k] >> 32);
        if (k > 0 && (uint32_t) (self->key[k - 1] >> 32) == tin)
            return err_fail (err, err_len,
                             "outage: edge %u listed twice; a component fails at most once",
                             self->edge[i]);
        while (sp > 0 && t->tout[self->edge[self->stack[sp - 1]]] <= tin)
            sp--;
        self->parent[i] = sp > 0 ? self->stack[sp - 1] : OUTAGE_NONE;
        self->stack[sp++] = i;
    }
    self->n = n;
    return 0;
}

static inline uint64_t s_val_of (const outage_t *self, uint32_t i)
{
    return self->tree->sub_cust[self->edge[i]] - self->cov[i];
}

void outage_fail (outage_t *self, uint32_t i)
{
    uint64_t v = s_val_of (self, i);
    self->active[i] = 1;
    uint32_t a = self->parent[i];
    while (a != OUTAGE_NONE) {
        self->cov[a] += v;
        if (self->active[a])
            return;
        a = self->parent[a];
    }
    self->out += v;
}

void outage_repair (outage_t *self, uint32_t i)
{
    uint64_t v = s_val_of (self, i);
    self->active[i] = 0;
    uint32_t a = self->parent[i];
    while (a != OUTAGE_NONE) {
        self->cov[a] -= v;
        if (self->active[a])
            return;
        a = self->parent[a];
    }
    self->out -= v;
}

uint64_t outage_customers_out (const outage_t *self)
{
    return self->out;
}

uint64_t outage_criticality (const outage_t *self, uint32_t i)
{
    if (!self->active[i])
        return 0;
    for (uint32_t a = self->parent[i]; a != OUTAGE_NONE; a = self->parent[a])
        if (self->active[a])
            return 0;
    return s_val_of (self, i);
}

bool outage_is_active (const outage_t *self, uint32_t i)
{
    return self->active[i] != 0;
}

uint32_t outage_forest_parent (const outage_t *self, uint32_t i)
{
    return self->parent[i];
}
