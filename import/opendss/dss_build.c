/*
 * dss_build.c - builds the study area from the circuit model (dss_build.h).
 * It joins power-delivery elements into components between buses, merges
 * parallel ones, opens loops (and ties between sources), orients a tree from
 * each source by breadth-first search, refuses a network that leaves too
 * many customers unconnected, places buses without coordinates from their
 * neighbours, splits a source's tree into its feeders at the substation
 * buses, assigns component kinds, overhead/underground and lengths, lays
 * the weather patches and fills the area. docs/import-opendss.md states
 * every rule for analysts.
 */
#include "dss_build.h"
#include "dss_value.h"
#include "errmsg.h"
#include "vec.h"

#include <ctype.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Component types; a K_DEVICE is a series reactor, capacitor or fault. */
enum { K_LINE = 0, K_SWITCH = 1, K_XFMR = 2, K_DEVICE = 3 };

typedef struct {
    uint32_t a, b;       /* buses */
    int type;            /* K_LINE, K_SWITCH, K_XFMR, K_DEVICE */
    uint32_t elem;       /* index in its table */
    double kv_a, kv_b;   /* transformer winding voltages at a and b */
    int phases;
    int dropped;         /* merged into another or opened */
} comp_t;

static uint32_t s_find (uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

static int s_line_phases (const dss_model_t *m, const dss_line_t *l)
{
    if (l->phases > 0)
        return l->phases;
    if (l->linecode) {
        uint32_t c = strmap_get (&m->codes.map, l->linecode);
        if (c != DSS_NONE && DSS_ITEM (m->codes, dss_linecode_t, c)->nphases > 0)
            return DSS_ITEM (m->codes, dss_linecode_t, c)->nphases;
    }
    if (l->node_phases[0] > 0)
        return l->node_phases[0];
    return 3;
}

/* Overhead/underground evidence of a line: -1 when there is none. The order
 * of the rules is documented in docs/import-opendss.md. */
static int s_line_ug (const dss_model_t *m, const dss_line_t *l)
{
    if (l->ug >= 0)
        return l->ug;
    if (l->geometry) {
        uint32_t g = strmap_get (&m->geoms.map, l->geometry);
        if (g != DSS_NONE && DSS_ITEM (m->geoms, dss_geometry_t, g)->ug >= 0)
            return DSS_ITEM (m->geoms, dss_geometry_t, g)->ug;
    }
    const dss_linecode_t *lc = NULL;
    if (l->linecode) {
        uint32_t c = strmap_get (&m->codes.map, l->linecode);
        if (c != DSS_NONE)
            lc = DSS_ITEM (m->codes, dss_linecode_t, c);
    }
    if (lc && lc->ug >= 0)
        return lc->ug;
    const char *dot = strchr (l->label, '.');
    int by_name = dss_ug_from_name (dot ? dot + 1 : l->label);
    if (by_name >= 0)
        return by_name;
    if (lc && lc->c_per_unit > 0) {
        double unit = lc->unit_m > 0 ? lc->unit_m
                      : l->has_units ? l->unit_m : m->opts->default_length_unit_m;
        double nf_per_km = lc->c_per_unit / unit * 1000.0;
        return nf_per_km > 100.0;
    }
    return -1;
}

static double s_line_length_m (const dss_model_t *m, const dss_line_t *l)
{
    if (l->is_switch || !l->has_length || l->length <= 0)
        return NAN;
    double unit = 0;
    if (l->has_units)
        unit = l->unit_m;
    else if (l->linecode) {
        uint32_t c = strmap_get (&m->codes.map, l->linecode);
        if (c != DSS_NONE)
            unit = DSS_ITEM (m->codes, dss_linecode_t, c)->unit_m;
    }
    if (unit <= 0)
        unit = m->opts->default_length_unit_m;
    return l->length * unit;
}

static const char *s_label (const dss_model_t *m, const comp_t *c)
{
    if (c->type == K_XFMR)
        return DSS_ITEM (m->xfmrs, dss_xfmr_t, c->elem)->label;
    if (c->type == K_DEVICE)
        return DSS_ITEM (m->pds, dss_pd_t, c->elem)->label;
    return DSS_ITEM (m->lines, dss_line_t, c->elem)->label;
}

static dss_where_t s_at (const dss_model_t *m, const comp_t *c)
{
    if (c->type == K_XFMR)
        return DSS_ITEM (m->xfmrs, dss_xfmr_t, c->elem)->at;
    if (c->type == K_DEVICE)
        return DSS_ITEM (m->pds, dss_pd_t, c->elem)->at;
    return DSS_ITEM (m->lines, dss_line_t, c->elem)->at;
}

static char *s_elem_name (const char *label)
{
    /* "New Line.L12" -> "line.l12" */
    const char *p = strncmp (label, "New ", 4) == 0 ? label + 4 : label;
    char *s = strdup (p);
    if (s)
        for (char *q = s; *q; q++)
            *q = (char) tolower ((unsigned char) *q);
    return s;
}

/* An element left out of the network (disabled or open) between two buses,
 * for naming what would join buses found unreachable. */
typedef struct {
    uint32_t a, b;
    const char *label;
    dss_where_t at;
    const char *why;
} cut_t;

/* Everything the phases of one build share: the model and its report, the
 * components, the forest found over them, and the area and names being
 * filled. The phases run in the order dss_build calls them; each returns
 * 0, or -1 with the message in err.
 *
 * Per bus (indexed like m->bus): par (upstream bus), via (component it is
 * fed through), kv, tree (source index), node_of (its node). Per node: bus
 * (node_bus), upstream node (node_up, DSS_NONE at a root), component
 * (node_via), feeder (node_feeder). Nodes of a feeder are contiguous, root
 * first, in breadth-first order. */
typedef struct {
    dss_model_t *m;
    opendss_report_t *rep;
    const opendss_opts_t *o;
    const char *master;
    char *err;
    size_t err_len;
    comp_t *comps;
    uint32_t n_comps;
    size_t cap_comps;
    cut_t *cuts;
    uint32_t n_cuts;
    size_t cap_cuts;
    uint32_t *src_bus;   /* the sources' buses, the circuit's first */
    double *src_kv;
    uint32_t n_src;
    size_t cap_src, cap_src_kv;
    uint32_t *parent, *deg, *adj_off, *adj, *load_count, *children;
    uint32_t *order, n_order; /* reached buses, breadth-first, tree after tree */
    uint32_t *par, *via, *tree, *node_of;
    double *kv;
    uint32_t *node_bus, *node_up, *node_via, *node_feeder, *edge_into;
    uint32_t n_nodes, n_edges, n_feeders, n_cust;
    uint32_t *depot_bus, n_depots;
    double x0, y0, ps;   /* the patches' origin and side */
    uint32_t nx, ny;     /* patches along x and y */
    area_t *area;
    opendss_names_t *names;
} build_t;

static void s_build_free (build_t *b)
{
    free (b->comps);
    free (b->cuts);
    free (b->src_bus);
    free (b->src_kv);
    free (b->parent);
    free (b->deg);
    free (b->adj_off);
    free (b->adj);
    free (b->load_count);
    free (b->children);
    free (b->order);
    free (b->par);
    free (b->via);
    free (b->tree);
    free (b->node_of);
    free (b->kv);
    free (b->node_bus);
    free (b->node_up);
    free (b->node_via);
    free (b->node_feeder);
    free (b->edge_into);
    free (b->depot_bus);
    opendss_names_destroy (&b->names);
    area_destroy (&b->area);
}

static int s_oom (build_t *b)
{
    return err_fail (b->err, b->err_len, "%s: out of memory building the area", b->master);
}

static int s_add_comp (build_t *b, comp_t c)
{
    if (VEC_RESERVE (b->comps, b->cap_comps, (size_t) b->n_comps + 1) != 0)
        return -1;
    b->comps[b->n_comps++] = c;
    return 0;
}

static int s_add_cut (build_t *b, uint32_t a, uint32_t c, const char *label, dss_where_t at,
                      int enabled)
{
    if (VEC_RESERVE (b->cuts, b->cap_cuts, (size_t) b->n_cuts + 1) != 0)
        return -1;
    b->cuts[b->n_cuts++] = (cut_t) {.a = a, .b = c, .label = label, .at = at,
                                    .why = enabled ? "is open (an Open command or a normally "
                                                     "open SwtControl)"
                                                   : "is disabled (enabled=no, Disable)"};
    return 0;
}

/* Phase 1: open points from SwtControl, the normal state, else the present
 * one, on any power-delivery element. */
static void s_open_points (build_t *b)
{
    dss_model_t *m = b->m;
    for (uint32_t i = 0; i < m->swts.n; i++) {
        const dss_swt_t *s = DSS_ITEM (m->swts, dss_swt_t, i);
        if (!s->enabled || !s->obj)
            continue;
        int open = s->normal >= 0 ? s->normal : s->state >= 0 ? s->state : s->action;
        if (open < 0)
            continue;
        int *op = NULL, *en = NULL;
        const char *label = NULL;
        if (dss_model_find_pd (m, s->obj, &op, &en, &label) != 0) {
            dss_model_warn (m, "%s:%d: %s: switched object '%s' is not a power-delivery "
                               "element defined before; ignored", s->at.file, s->at.line,
                            s->label, s->obj);
            continue;
        }
        *op = open;
    }
}

/* Phase 2a: a component per enabled, closed line or switch. */
static int s_line_comps (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    for (uint32_t i = 0; i < m->lines.n; i++) {
        dss_line_t *l = DSS_ITEM (m->lines, dss_line_t, i);
        if (l->enabled) {
            if (l->is_switch)
                rep->switches++;
            else
                rep->lines++;
        } else
            rep->disabled++;
        for (int k = 0; k < 2; k++)
            if (l->bus[k] == DSS_NONE) {
                if (!l->enabled)
                    goto next;
                return err_fail (b->err, b->err_len, "%s:%d: %s: bus%d is not given",
                                 l->at.file, l->at.line, l->label, k + 1);
            }
        if (l->enabled)
            m->bus[l->bus[0]].referenced = m->bus[l->bus[1]].referenced = 1;
        if (!l->enabled || l->open) {
            if (l->enabled)
                rep->open_points++;
            if (s_add_cut (b, l->bus[0], l->bus[1], l->label, l->at, l->enabled) != 0)
                return s_oom (b);
            continue;
        }
        if (l->bus[0] == l->bus[1]) {
            rep->self_loops++;
            continue;
        }
        comp_t c = {.a = l->bus[0], .b = l->bus[1], .type = l->is_switch ? K_SWITCH : K_LINE,
                    .elem = i, .phases = s_line_phases (m, l)};
        if (s_add_comp (b, c) != 0)
            return s_oom (b);
    next:;
    }
    return 0;
}

/* Phase 2b: a component per enabled, closed transformer (or
 * autotransformer) and winding past the first. */
static int s_xfmr_comps (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    for (uint32_t i = 0; i < m->xfmrs.n; i++) {
        dss_xfmr_t *x = DSS_ITEM (m->xfmrs, dss_xfmr_t, i);
        if (!x->enabled) {
            rep->disabled++;
            for (int w = 1; w < x->nw; w++)
                if (x->bus[0] != DSS_NONE && x->bus[w] != DSS_NONE
                    && s_add_cut (b, x->bus[0], x->bus[w], x->label, x->at, 0) != 0)
                    return s_oom (b);
            continue;
        }
        rep->transformers++;
        for (int w = 0; w < x->nw; w++)
            if (x->bus[w] == DSS_NONE)
                return err_fail (b->err, b->err_len, "%s:%d: %s: winding %d has no bus",
                                 x->at.file, x->at.line, x->label, w + 1);
        for (int w = 0; w < x->nw; w++)
            m->bus[x->bus[w]].referenced = 1;
        if (x->open) {
            rep->open_points++;
            for (int w = 1; w < x->nw; w++)
                if (s_add_cut (b, x->bus[0], x->bus[w], x->label, x->at, 1) != 0)
                    return s_oom (b);
            continue;
        }
        /* A transformer joins its first winding's bus to each other one. */
        for (int w = 1; w < x->nw; w++) {
            if (x->bus[w] == x->bus[0]) {
                rep->self_loops++;
                continue;
            }
            comp_t c = {.a = x->bus[0], .b = x->bus[w], .type = K_XFMR, .elem = i,
                        .kv_a = x->kv[0], .kv_b = x->kv[w], .phases = x->phases};
            if (s_add_comp (b, c) != 0)
                return s_oom (b);
        }
    }
    return 0;
}

/* Phase 2c: a component per enabled, closed series reactor, capacitor or
 * fault (bus2 on another bus than bus1); shunt ones join nothing. */
static int s_device_comps (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    for (uint32_t i = 0; i < m->pds.n; i++) {
        dss_pd_t *d = DSS_ITEM (m->pds, dss_pd_t, i);
        if (d->bus[0] == DSS_NONE || d->bus[1] == DSS_NONE || d->bus[0] == d->bus[1]) {
            rep->ignored_elements++; /* a shunt element */
            continue;
        }
        if (d->enabled)
            m->bus[d->bus[0]].referenced = m->bus[d->bus[1]].referenced = 1;
        if (!d->enabled || d->open) {
            if (d->enabled)
                rep->open_points++;
            else
                rep->disabled++;
            if (s_add_cut (b, d->bus[0], d->bus[1], d->label, d->at, d->enabled) != 0)
                return s_oom (b);
            continue;
        }
        rep->series_devices++;
        comp_t c = {.a = d->bus[0], .b = d->bus[1], .type = K_DEVICE, .elem = i,
                    .phases = d->phases};
        if (s_add_comp (b, c) != 0)
            return s_oom (b);
    }
    return 0;
}

/* Phase 2d: the sources: the circuit's, then every other enabled Vsource. */
static int s_sources (build_t *b)
{
    dss_model_t *m = b->m;
    if (VEC_RESERVE (b->src_bus, b->cap_src, (size_t) m->srcs.n + 1) != 0
        || VEC_RESERVE (b->src_kv, b->cap_src_kv, (size_t) m->srcs.n + 1) != 0)
        return s_oom (b);
    b->src_bus[0] = m->circ_bus;
    b->src_kv[0] = m->circ_kv;
    b->n_src = 1;
    m->bus[m->circ_bus].referenced = 1;
    for (uint32_t i = 0; i < m->srcs.n; i++) {
        const dss_src_t *v = DSS_ITEM (m->srcs, dss_src_t, i);
        if (!v->enabled)
            continue;
        if (v->bus == DSS_NONE)
            return err_fail (b->err, b->err_len, "%s:%d: %s: bus1 is not given", v->at.file,
                             v->at.line, v->label);
        uint32_t k;
        for (k = 0; k < b->n_src && b->src_bus[k] != v->bus; k++)
            ;
        if (k < b->n_src)
            continue; /* a second source on one bus adds no root */
        m->bus[v->bus].referenced = 1;
        b->src_bus[b->n_src] = v->bus;
        b->src_kv[b->n_src++] = v->kv;
    }
    b->rep->sources = b->n_src;
    return 0;
}

/* Phase 2e: loads per bus, and the buses anything refers to. */
static int s_load_buses (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    b->load_count = calloc (m->n_bus ? m->n_bus : 1, sizeof *b->load_count);
    if (!b->load_count)
        return s_oom (b);
    for (uint32_t i = 0; i < m->loads.n; i++) {
        dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, i);
        if (!l->enabled) {
            rep->disabled++;
            continue;
        }
        if (l->bus == DSS_NONE)
            return err_fail (b->err, b->err_len, "%s:%d: %s: bus1 is not given", l->at.file,
                             l->at.line, l->label);
        rep->loads++;
        rep->customers_defined += (uint64_t) l->numcust;
        m->bus[l->bus].referenced = 1;
        b->load_count[l->bus]++;
    }
    for (uint32_t i = 0; i < m->n_bus; i++)
        if (m->bus[i].referenced)
            rep->buses++;
    return 0;
}

/* Phase 2: components between buses, the sources and the loads. */
static int s_components (build_t *b)
{
    if (s_line_comps (b) != 0 || s_xfmr_comps (b) != 0 || s_device_comps (b) != 0
        || s_sources (b) != 0)
        return -1;
    return s_load_buses (b);
}

/* Phase 3: parallel elements between the same two buses become one
 * component: a transformer wins over a line, a line over a series device,
 * that over a switch; phases add up (at most 3). */
static int s_merge_parallel (build_t *b)
{
    strmap_t pairs = {0};
    for (uint32_t i = 0; i < b->n_comps; i++) {
        comp_t *c = &b->comps[i];
        char key[32];
        uint32_t lo = c->a < c->b ? c->a : c->b, hi = c->a < c->b ? c->b : c->a;
        snprintf (key, sizeof key, "%u:%u", lo, hi);
        uint32_t j = strmap_get (&pairs, key);
        if (j == DSS_NONE) {
            if (strmap_put (&pairs, key, i) != 0) {
                strmap_free (&pairs);
                return s_oom (b);
            }
            continue;
        }
        comp_t *keep = &b->comps[j];
        static const int rank[4] = {2, 0, 3, 1}; /* line, switch, transformer, device */
        int ph = keep->phases + c->phases;
        if (rank[c->type] > rank[keep->type]) {
            comp_t t = *keep;
            *keep = *c;
            *c = t;
        }
        keep->phases = ph > 3 ? 3 : ph;
        c->dropped = 1;
        b->rep->parallel_merged++;
    }
    strmap_free (&pairs);
    return 0;
}

/* Phase 4: loops: a spanning forest that keeps lines, transformers and
 * series devices first, so that a loop is opened at one of its switches
 * when it has one. The sources start out joined, so a path from one source
 * to another is opened like a loop and every tree has one source. */
static int s_open_loops (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    b->parent = malloc ((m->n_bus ? m->n_bus : 1) * sizeof *b->parent);
    if (!b->parent)
        return s_oom (b);
    for (uint32_t i = 0; i < m->n_bus; i++)
        b->parent[i] = i;
    for (uint32_t k = 1; k < b->n_src; k++)
        b->parent[s_find (b->parent, b->src_bus[k])] = s_find (b->parent, b->src_bus[0]);
    for (int pass = 0; pass < 2; pass++)
        for (uint32_t i = 0; i < b->n_comps; i++) {
            comp_t *c = &b->comps[i];
            if (c->dropped || (pass == 0) != (c->type != K_SWITCH))
                continue;
            uint32_t ra = s_find (b->parent, c->a), rb = s_find (b->parent, c->b);
            if (ra == rb) {
                c->dropped = 2;
                if (rep->opened_loops == 0) {
                    dss_where_t at = s_at (m, c);
                    dss_model_warn (m, "%s:%d: %s closes a loop and is opened to keep the feeder "
                                       "radial", at.file, at.line, s_label (m, c));
                }
                rep->opened_loops++;
            } else
                b->parent[ra] = rb;
        }
    return 0;
}

/* The adjacency of the kept components, as CSR lists per bus (adj_off,
 * adj). 0 / -1 (out of memory). */
static int s_adjacency (build_t *b)
{
    uint32_t nb = b->m->n_bus;
    for (uint32_t i = 0; i < b->n_comps; i++)
        if (!b->comps[i].dropped) {
            b->deg[b->comps[i].a]++;
            b->deg[b->comps[i].b]++;
        }
    for (uint32_t i = 0; i < nb; i++)
        b->adj_off[i + 1] = b->adj_off[i] + b->deg[i];
    b->adj = malloc ((b->adj_off[nb] ? b->adj_off[nb] : 1) * sizeof *b->adj);
    if (!b->adj)
        return -1;
    memset (b->deg, 0, (nb + 1) * sizeof *b->deg);
    for (uint32_t i = 0; i < b->n_comps; i++)
        if (!b->comps[i].dropped) {
            const comp_t *c = &b->comps[i];
            b->adj[b->adj_off[c->a] + b->deg[c->a]++] = i;
            b->adj[b->adj_off[c->b] + b->deg[c->b]++] = i;
        }
    return 0;
}

/* Phase 5: breadth-first search from each source over the kept
 * components: the order buses are reached in, each bus's upstream bus,
 * component, voltage and tree. */
static int s_orient (build_t *b)
{
    dss_model_t *m = b->m;
    uint32_t nb = m->n_bus, n1 = nb ? nb : 1;
    b->deg = calloc (nb + 1, sizeof *b->deg);
    b->adj_off = calloc (nb + 1, sizeof *b->adj_off);
    b->order = malloc (n1 * sizeof *b->order);
    b->par = malloc (n1 * sizeof *b->par);
    b->via = malloc (n1 * sizeof *b->via);
    b->tree = malloc (n1 * sizeof *b->tree);
    b->kv = calloc (n1, sizeof *b->kv);
    if (!b->deg || !b->adj_off || !b->order || !b->par || !b->via || !b->tree || !b->kv
        || s_adjacency (b) != 0)
        return s_oom (b);
    for (uint32_t i = 0; i < nb; i++)
        b->tree[i] = b->par[i] = b->via[i] = DSS_NONE;
    uint32_t n = 0;
    for (uint32_t t = 0; t < b->n_src; t++) {
        uint32_t s = b->src_bus[t], first = n;
        b->tree[s] = t;
        b->kv[s] = b->src_kv[t];
        b->order[n++] = s;
        for (uint32_t q = first; q < n; q++) {
            uint32_t u = b->order[q];
            for (uint32_t k = b->adj_off[u]; k < b->adj_off[u + 1]; k++) {
                const comp_t *c = &b->comps[b->adj[k]];
                uint32_t v = c->a == u ? c->b : c->a;
                if (b->tree[v] != DSS_NONE)
                    continue;
                b->tree[v] = t;
                b->par[v] = u;
                b->via[v] = b->adj[k];
                b->kv[v] = c->type == K_XFMR ? (c->a == v ? c->kv_a : c->kv_b) : b->kv[u];
                b->order[n++] = v;
            }
        }
        if (t == 0 && n - first < 2)
            return err_fail (b->err, b->err_len, "%s:%d: %s: the source bus '%s' is connected to "
                             "no power-delivery element (line, switch, transformer, series "
                             "reactor or capacitor)", m->circ_at.file, m->circ_at.line,
                             m->circ_label, m->bus[m->circ_bus].name);
    }
    b->n_order = n;
    return 0;
}

/* The message naming what would join unreachable bus u: the first
 * disabled or open element between it (or another unreachable bus) and a
 * connected bus, written to out. */
static void s_cut_hint (const build_t *b, char *out, size_t len)
{
    out[0] = '\0';
    for (uint32_t i = 0; i < b->n_cuts; i++) {
        const cut_t *c = &b->cuts[i];
        int ra = b->tree[c->a] != DSS_NONE, rb = b->tree[c->b] != DSS_NONE;
        if (ra == rb)
            continue;
        uint32_t off = ra ? c->b : c->a;
        snprintf (out, len, "; %s (%s:%d) %s and would join bus '%s' to the network", c->label,
                  c->at.file, c->at.line, c->why, b->m->bus[off].name);
        return;
    }
}

/* Phase 6: buses no source reaches are dropped with their loads; when
 * those loads hold more than max_unreachable of the customers, the import
 * fails naming the first of them and what would join them. */
static int s_reach (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    char first[3][96];
    int n_first = 0;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        const dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, i);
        if (!l->enabled)
            continue;
        if (b->tree[l->bus] == DSS_NONE) {
            rep->dropped_loads++;
            rep->dropped_customers += (uint64_t) l->numcust;
            int seen = 0;
            for (int k = 0; k < n_first; k++)
                seen |= strcmp (first[k], m->bus[l->bus].name) == 0;
            if (!seen && n_first < 3)
                snprintf (first[n_first++], sizeof first[0], "%s", m->bus[l->bus].name);
            continue;
        }
        rep->imported_loads++;
        rep->imported_customers += (uint64_t) l->numcust;
        if (l->numcust > 0)
            b->n_cust++;
    }
    for (uint32_t i = 0; i < m->n_bus; i++)
        if (m->bus[i].referenced && b->tree[i] == DSS_NONE)
            rep->unreachable_buses++;
    if (rep->dropped_loads == 0) {
        if (rep->unreachable_buses)
            dss_model_warn (m, "%u buses carrying no load are not connected to a source and are "
                               "dropped", rep->unreachable_buses);
        return 0;
    }
    char names[320] = "", hint[600];
    for (int k = 0; k < n_first; k++) {
        size_t used = strlen (names);
        snprintf (names + used, sizeof names - used, "%s'%s'", k ? ", " : "", first[k]);
    }
    s_cut_hint (b, hint, sizeof hint);
    double share = rep->customers_defined
                       ? (double) rep->dropped_customers / (double) rep->customers_defined
                       : 1.0;
    if (rep->dropped_customers > 0 && share > b->o->max_unreachable)
        return err_fail (b->err, b->err_len,
                         "%s: %u of %u loads (%llu of %llu customers, %.1f %%) are on buses not "
                         "connected to a source, more than the %.1f %% allowed "
                         "(--max-unreachable); first such buses: %s%s", b->master,
                         rep->dropped_loads, rep->loads,
                         (unsigned long long) rep->dropped_customers,
                         (unsigned long long) rep->customers_defined, 100.0 * share,
                         100.0 * b->o->max_unreachable, names, hint);
    dss_model_warn (m, "%u loads (%llu customers) on buses not connected to a source are "
                       "dropped: %s%s", rep->dropped_loads,
                    (unsigned long long) rep->dropped_customers, names, hint);
    return 0;
}

/* The length in metres a placement weighs the component into bus v with:
 * a line's length, 0 for point devices, plus a millimetre so that a chain
 * of devices is spread evenly. */
static double s_place_weight (const build_t *b, uint32_t v)
{
    const comp_t *c = &b->comps[b->via[v]];
    double len = 0;
    if (c->type == K_LINE) {
        len = s_line_length_m (b->m, DSS_ITEM (b->m->lines, dss_line_t, c->elem));
        if (!isfinite (len))
            len = 0;
    }
    return len + 1e-3;
}

/* Phase 7: coordinates in the area's units; then every connected bus
 * without coordinates is placed between its nearest upstream and downstream
 * buses with coordinates, in proportion to the line lengths between them,
 * or at the one it has. --require-coords refuses instead. */
static int s_place (build_t *b)
{
    dss_model_t *m = b->m;
    double sx = b->o->coord_unit_m;
    uint32_t missing = 0, first = DSS_NONE;
    for (uint32_t q = 0; q < b->n_order; q++) {
        dss_bus_t *bs = &m->bus[b->order[q]];
        if (!bs->has_xy && dss_model_kept_xy (m, bs->name, &bs->x, &bs->y, &bs->geo))
            bs->has_xy = 1;
        if (bs->has_xy && !bs->geo) {
            bs->x *= sx;
            bs->y *= sx;
        } else if (!bs->has_xy && missing++ == 0)
            first = b->order[q];
    }
    if (missing == 0)
        return 0;
    const dss_bus_t *fb = &m->bus[first];
    char what[400];
    if (b->via[first] == DSS_NONE)
        snprintf (what, sizeof what, "%s:%d: %s: source bus '%s'", m->circ_at.file,
                  m->circ_at.line, m->circ_label, fb->name);
    else {
        const comp_t *c = &b->comps[b->via[first]];
        dss_where_t at = s_at (m, c);
        snprintf (what, sizeof what, "%s:%d: %s: bus '%s'", at.file, at.line, s_label (m, c),
                  fb->name);
    }
    if (missing == b->n_order)
        return err_fail (b->err, b->err_len, "%s: no connected bus has coordinates (%s has "
                         "none)%s; give a coordinate file with --coords", b->master, what,
                         m->coords_given ? "" : ": no Buscoords or LatLongCoords command was given");
    if (b->o->require_coords)
        return err_fail (b->err, b->err_len, "%s has no coordinates%s, and --require-coords "
                         "refuses to place it (%u connected buses have none)", what,
                         m->coords_given ? "" : " (no Buscoords command was given)", missing);
    uint32_t nb = m->n_bus;
    double *dd = malloc ((nb ? nb : 1) * sizeof *dd), *du = malloc ((nb ? nb : 1) * sizeof *du);
    uint32_t *dn = malloc ((nb ? nb : 1) * sizeof *dn), *ua = malloc ((nb ? nb : 1) * sizeof *ua);
    if (!dd || !du || !dn || !ua) {
        free (dd);
        free (du);
        free (dn);
        free (ua);
        return s_oom (b);
    }
    /* Nearest bus with coordinates downstream (dn, at distance dd) ... */
    for (uint32_t q = 0; q < b->n_order; q++) {
        uint32_t v = b->order[q];
        dd[v] = m->bus[v].has_xy ? 0 : INFINITY;
        dn[v] = m->bus[v].has_xy ? v : DSS_NONE;
    }
    for (uint32_t q = b->n_order; q-- > 0;) {
        uint32_t v = b->order[q], p = b->par[v];
        if (p == DSS_NONE || dn[v] == DSS_NONE)
            continue;
        double d = dd[v] + s_place_weight (b, v);
        if (d < dd[p]) {
            dd[p] = d;
            dn[p] = dn[v];
        }
    }
    /* ... and upstream: ua[v] is the anchor v's children interpolate from,
     * at distance du[v] from v: v itself when it has coordinates of its own
     * or was placed from below only, else its parent's anchor. */
    for (uint32_t q = 0; q < b->n_order; q++) {
        uint32_t v = b->order[q], p = b->par[v];
        dss_bus_t *bs = &m->bus[v];
        uint32_t anchor = p == DSS_NONE ? DSS_NONE : ua[p];
        double dist = p == DSS_NONE ? 0 : du[p] + s_place_weight (b, v);
        if (!bs->has_xy) {
            const dss_bus_t *up = anchor != DSS_NONE ? &m->bus[anchor] : NULL;
            const dss_bus_t *down = dn[v] != DSS_NONE ? &m->bus[dn[v]] : NULL;
            if (up && down) {
                double t = dist / (dist + dd[v]);
                bs->x = up->x + t * (down->x - up->x);
                bs->y = up->y + t * (down->y - up->y);
            } else if (up || down) {
                bs->x = (up ? up : down)->x;
                bs->y = (up ? up : down)->y;
            }
            if (up || down) {
                bs->has_xy = bs->placed = 1;
                b->rep->buses_placed++;
            }
        }
        if (bs->has_xy && (!bs->placed || anchor == DSS_NONE)) {
            ua[v] = v;
            du[v] = 0;
        } else {
            ua[v] = anchor;
            du[v] = dist;
        }
    }
    free (dd);
    free (du);
    free (dn);
    free (ua);
    for (uint32_t q = 0; q < b->n_order; q++)
        if (!m->bus[b->order[q]].has_xy)
            return err_fail (b->err, b->err_len, "%s: no bus connected to source bus '%s' has "
                             "coordinates, so bus '%s' cannot be placed; give them with --coords",
                             b->master,
                             m->bus[b->src_bus[b->tree[b->order[q]]]].name,
                             m->bus[b->order[q]].name);
    return 0;
}

/* Whether bus v is a substation bus: fed through a transformer from at
 * least sub_kv to below it. */
static int s_is_substation (const build_t *b, uint32_t v)
{
    if (b->via[v] == DSS_NONE)
        return 0;
    const comp_t *c = &b->comps[b->via[v]];
    if (c->type != K_XFMR)
        return 0;
    double up = c->a == v ? c->kv_b : c->kv_a;
    return up >= b->o->sub_kv && b->kv[v] < b->o->sub_kv;
}

/* Adds a depot at bus unless one stands there. 0 / -1 (out of memory). */
static int s_add_depot (build_t *b, uint32_t bus)
{
    for (uint32_t k = 0; k < b->n_depots; k++)
        if (b->depot_bus[k] == bus)
            return 0;
    uint32_t *nd = realloc (b->depot_bus, (b->n_depots + 1) * sizeof *nd);
    if (!nd)
        return -1;
    b->depot_bus = nd;
    b->depot_bus[b->n_depots++] = bus;
    return 0;
}

/* Phase 8: feeders and nodes. A source's tree is one feeder rooted at the
 * source unless its substation buses have two or more feeder heads (edges
 * leaving them downstream) in all: then each head starts a feeder rooted at
 * a node of its own at the substation bus, and what is above the heads
 * (the source, sub-transmission, substation transformers and buses) is a
 * feeder of its own, the supply, rooted at the source. */
static int s_feeders (build_t *b)
{
    dss_model_t *m = b->m;
    uint32_t nb = m->n_bus, no = b->n_order;
    uint32_t *heads = calloc (b->n_src, sizeof *heads);
    uint32_t *tree_first = malloc (b->n_src * sizeof *tree_first);
    uint32_t *fid = malloc ((nb ? nb : 1) * sizeof *fid), *start = NULL;
    uint8_t *is_sub = calloc (nb ? nb : 1, 1);
    int rc = -1;
    if (!heads || !tree_first || !fid || !is_sub)
        goto done;
    for (uint32_t q = 0; q < no; q++) {
        uint32_t v = b->order[q], p = b->par[v];
        is_sub[v] = (uint8_t) s_is_substation (b, v);
        if (p != DSS_NONE && is_sub[p])
            heads[b->tree[v]]++;
    }
    /* Feeder ids: per tree, the supply first when it splits (two heads or
     * more), then one per head in breadth-first order; the root of a head's
     * feeder is an extra node. */
    uint32_t nf = 0, n_roots = 0;
    for (uint32_t t = 0; t < b->n_src; t++) {
        tree_first[t] = nf++;
        if (heads[t] < 2)
            heads[t] = 0;
    }
    /* Depots: at each substation bus of a split tree, else at the source. */
    for (uint32_t q = 0; q < no; q++) {
        uint32_t v = b->order[q], p = b->par[v];
        bool head = p != DSS_NONE && heads[b->tree[v]] && is_sub[p];
        fid[v] = p == DSS_NONE ? tree_first[b->tree[v]] : head ? nf++ : fid[p];
        n_roots += head;
        if (heads[b->tree[v]] && is_sub[v] && s_add_depot (b, v) != 0)
            goto done;
    }
    for (uint32_t t = 0; t < b->n_src; t++)
        if (!heads[t] && s_add_depot (b, b->src_bus[t]) != 0)
            goto done;
    b->n_feeders = nf;
    b->n_nodes = no + n_roots;
    b->n_edges = no - b->n_src;
    uint32_t nn = b->n_nodes;
    start = calloc ((size_t) nf + 1, sizeof *start);
    b->node_of = malloc ((nb ? nb : 1) * sizeof *b->node_of);
    b->node_bus = malloc (nn * sizeof *b->node_bus);
    b->node_up = malloc (nn * sizeof *b->node_up);
    b->node_via = malloc (nn * sizeof *b->node_via);
    b->node_feeder = malloc (nn * sizeof *b->node_feeder);
    b->edge_into = malloc (nn * sizeof *b->edge_into);
    if (!start || !b->node_of || !b->node_bus || !b->node_up || !b->node_via || !b->node_feeder
        || !b->edge_into)
        goto done;
    for (uint32_t i = 0; i < nb; i++)
        b->node_of[i] = DSS_NONE;
    /* Counting sort by feeder keeps breadth-first order inside each; a
     * head's feeder gets one more node, its root, in front. */
    for (uint32_t q = 0; q < no; q++) {
        uint32_t v = b->order[q], p = b->par[v];
        start[fid[v] + 1] += (p != DSS_NONE && heads[b->tree[v]] && is_sub[p]) ? 2 : 1;
    }
    for (uint32_t f = 0; f < nf; f++)
        start[f + 1] += start[f];
    for (uint32_t q = 0; q < no; q++) {
        uint32_t v = b->order[q], p = b->par[v];
        uint32_t f = fid[v], n = start[f]++;
        uint32_t up = p == DSS_NONE ? DSS_NONE : b->node_of[p];
        if (p != DSS_NONE && heads[b->tree[v]] && is_sub[p]) {
            /* The feeder's root: a node of its own at the substation bus. */
            b->node_bus[n] = p;
            b->node_up[n] = DSS_NONE;
            b->node_via[n] = DSS_NONE;
            b->node_feeder[n] = f;
            up = n;
            n = start[f]++;
        }
        b->node_of[v] = n;
        b->node_bus[n] = v;
        b->node_up[n] = up;
        b->node_via[n] = b->via[v];
        b->node_feeder[n] = f;
    }
    /* Edges in node order: each node's upstream node comes before it. */
    for (uint32_t n = 0, ei = 0; n < nn; n++)
        b->edge_into[n] = b->node_up[n] != DSS_NONE ? ei++ : DSS_NONE;
    b->rep->substations = 0;
    for (uint32_t k = 0; k < b->n_depots; k++)
        b->rep->substations += is_sub[b->depot_bus[k]];
    rc = 0;
done:
    free (heads);
    free (tree_first);
    free (fid);
    free (is_sub);
    free (start);
    return rc == 0 ? 0 : s_oom (b);
}

/* Phase 9: the extent and the weather patches over it; allocates the area
 * and fills its nodes, patches, feeder roots and depots. */
static int s_patches (build_t *b)
{
    const opendss_opts_t *o = b->o;
    const dss_model_t *m = b->m;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t n = 0; n < b->n_nodes; n++) {
        const dss_bus_t *bs = &m->bus[b->node_bus[n]];
        x0 = fmin (x0, bs->x);
        y0 = fmin (y0, bs->y);
        x1 = fmax (x1, bs->x);
        y1 = fmax (y1, bs->y);
    }
    x0 -= o->patch_margin_m;
    y0 -= o->patch_margin_m;
    x1 += o->patch_margin_m;
    y1 += o->patch_margin_m;
    double ps = o->patch_size_m;
    double fx = ceil ((x1 - x0) / ps), fy = ceil ((y1 - y0) / ps);
    if (!(fx >= 1))
        fx = 1;
    if (!(fy >= 1))
        fy = 1;
    if (fx * fy > 4e6)
        return err_fail (b->err, b->err_len, "%s: the network spans %.0f x %.0f m, which needs "
                         "%.0f weather patches; check the coordinate unit (coord_unit_m = %g)",
                         b->master, x1 - x0, y1 - y0, fx * fy, o->coord_unit_m);
    uint32_t nx = (uint32_t) fx, ny = (uint32_t) fy;
    b->x0 = x0;
    b->y0 = y0;
    b->ps = ps;
    b->nx = nx;
    b->ny = ny;

    area_t *area = b->area = area_new (b->n_nodes, b->n_edges, b->n_feeders, b->n_cust,
                                       nx * ny, b->n_depots);
    if (!area)
        return s_oom (b);
    const char *aname = (o->name && *o->name) ? o->name : m->circ_name;
    snprintf (area->name, sizeof area->name, "%s", aname);
    area->srid = o->srid;
    for (uint32_t n = 0; n < b->n_nodes; n++) {
        const dss_bus_t *bs = &m->bus[b->node_bus[n]];
        area->node_x[n] = bs->x;
        area->node_y[n] = bs->y;
        if (b->node_up[n] == DSS_NONE)
            area->feeder_root[b->node_feeder[n]] = n;
    }
    for (uint32_t iy = 0; iy < ny; iy++)
        for (uint32_t ix = 0; ix < nx; ix++) {
            double *box = area->patch_box + 4 * ((size_t) iy * nx + ix);
            box[0] = x0 + ix * ps;
            box[1] = y0 + iy * ps;
            box[2] = x0 + (ix + 1) * ps;
            box[3] = y0 + (iy + 1) * ps;
        }
    for (uint32_t k = 0; k < b->n_depots; k++) {
        area->depot_x[k] = m->bus[b->depot_bus[k]].x;
        area->depot_y[k] = m->bus[b->depot_bus[k]].y;
    }
    return 0;
}

/* The kind of the edge into node n fed through line l (not a transformer),
 * lv telling whether its far bus is low voltage. */
static int s_line_kind (const build_t *b, const dss_line_t *l, uint32_t n, int lv,
                        int phases)
{
    const char *dot = strchr (l->label, '.');
    char low[256];
    dss_lower (low, sizeof low, dot ? dot + 1 : l->label);
    int named = strstr (low, "service") || strstr (low, "svc");
    if (l->service_file || named)
        return KIND_SERVICE;
    if (lv)
        return (b->load_count[b->node_bus[n]] > 0 && b->children[n] == 0) ? KIND_SERVICE
                                                                          : KIND_SECONDARY;
    return phases >= 3 ? KIND_PRIMARY : KIND_LATERAL;
}

/* The edge into node n: its ends, kind, construction, length and patch. */
static void s_fill_edge (build_t *b, uint32_t n)
{
    const dss_model_t *m = b->m;
    const opendss_opts_t *o = b->o;
    area_t *area = b->area;
    uint32_t e = b->edge_into[n], from = b->node_up[n];
    const comp_t *c = &b->comps[b->node_via[n]];
    uint32_t down = b->node_bus[n];
    area->edge_from[e] = from;
    area->edge_to[e] = n;
    area->edge_feeder[e] = b->node_feeder[n];
    int lv = b->kv[down] < o->lv_kv;
    int kind, ug = -1;
    double len = NAN;
    if (c->type == K_LINE || c->type == K_SWITCH) {
        const dss_line_t *l = DSS_ITEM (m->lines, dss_line_t, c->elem);
        kind = s_line_kind (b, l, n, lv, c->phases);
        ug = s_line_ug (m, l);
        len = s_line_length_m (m, l);
    } else {
        kind = lv ? KIND_SECONDARY : c->phases >= 3 ? KIND_PRIMARY : KIND_LATERAL;
        const char *label = s_label (m, c), *dot = strchr (label, '.');
        ug = dss_ug_from_name (dot ? dot + 1 : label);
    }
    if (ug < 0) {
        /* No evidence: a switch, transformer or device is built like the
         * component that feeds it (filled before this one: edges are in
         * node order); anything else takes the user's default. */
        uint32_t fe = b->edge_into[from];
        ug = (c->type != K_LINE && fe != DSS_NONE) ? !area->edge_overhead[fe]
                                                   : o->underground_default;
    }
    if (!isfinite (len))
        len = hypot (area->node_x[n] - area->node_x[from], area->node_y[n] - area->node_y[from]);
    area->edge_kind[e] = (uint8_t) kind;
    area->edge_overhead[e] = (uint8_t) !ug;
    area->edge_veg[e] = ug ? 0.0f : (float) o->veg_overhead;
    area->edge_length[e] = len;
    double mx = 0.5 * (area->node_x[n] + area->node_x[from]);
    double my = 0.5 * (area->node_y[n] + area->node_y[from]);
    long ix = (long) floor ((mx - b->x0) / b->ps), iy = (long) floor ((my - b->y0) / b->ps);
    ix = ix < 0 ? 0 : ix >= (long) b->nx ? (long) b->nx - 1 : ix;
    iy = iy < 0 ? 0 : iy >= (long) b->ny ? (long) b->ny - 1 : iy;
    area->edge_patch[e] = (uint32_t) iy * b->nx + (uint32_t) ix;
    b->rep->edges_by_kind[kind]++;
    if (ug)
        b->rep->edges_underground++;
    else
        b->rep->edges_overhead++;
}

/* Whether load l becomes a customer point: enabled, with customers, on a
 * bus connected to a source. */
static bool s_is_customer (const build_t *b, const dss_load_t *l)
{
    return l->enabled && b->tree[l->bus] != DSS_NONE && l->numcust > 0;
}

/* Phase 10: the edges, with children per node for the "LV line ending at
 * a load" service rule; then the customer points, and the area checked. */
static int s_edges (build_t *b)
{
    const dss_model_t *m = b->m;
    area_t *area = b->area;
    b->children = calloc (b->n_nodes, sizeof *b->children);
    if (!b->children)
        return s_oom (b);
    for (uint32_t n = 0; n < b->n_nodes; n++)
        if (b->node_up[n] != DSS_NONE)
            b->children[b->node_up[n]]++;
    for (uint32_t n = 0; n < b->n_nodes; n++)
        if (b->node_up[n] != DSS_NONE)
            s_fill_edge (b, n);
    uint32_t ci = 0;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        const dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, i);
        if (!s_is_customer (b, l))
            continue;
        uint32_t n = b->node_of[l->bus];
        area->cust_node[ci] = n;
        area->cust_x[ci] = area->node_x[n];
        area->cust_y[ci] = area->node_y[n];
        area->cust_count[ci] = (uint32_t) l->numcust;
        ci++;
    }
    b->rep->nodes = b->n_nodes;
    b->rep->customers = b->n_cust;
    b->rep->customer_count = area_total_customers (area);
    char verr[256];
    if (area_validate (area, verr, sizeof verr) != 0)
        return err_fail (b->err, b->err_len, "%s: the imported area is not valid: %s", b->master,
                         verr);
    return 0;
}

/* The names of the area's nodes (buses), edges (elements) and customers
 * (loads), for the caller of dss_build. */
static int s_names (build_t *b)
{
    const dss_model_t *m = b->m;
    uint32_t n_nodes = b->n_nodes, n_cust = b->n_cust;
    opendss_names_t *names = b->names = calloc (1, sizeof *names);
    if (!names)
        return s_oom (b);
    snprintf (names->circuit, sizeof names->circuit, "%s", m->circ_name);
    names->node_name = calloc (n_nodes, sizeof (char *));
    names->edge_name = calloc (b->n_edges ? b->n_edges : 1, sizeof (char *));
    names->cust_name = calloc (n_cust ? n_cust : 1, sizeof (char *));
    if (!names->node_name || !names->edge_name || !names->cust_name)
        return s_oom (b);
    names->n_nodes = n_nodes;
    names->n_edges = b->n_edges;
    names->n_customers = n_cust;
    for (uint32_t n = 0; n < n_nodes; n++) {
        if (!(names->node_name[n] = strdup (m->bus[b->node_bus[n]].name)))
            return s_oom (b);
        if (b->node_up[n] != DSS_NONE
            && !(names->edge_name[b->edge_into[n]] = s_elem_name (s_label (m, &b->comps[b->node_via[n]]))))
            return s_oom (b);
    }
    uint32_t ci = 0;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        const dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, i);
        if (s_is_customer (b, l) && !(names->cust_name[ci++] = s_elem_name (l->label)))
            return s_oom (b);
    }
    return 0;
}

area_t *dss_build (dss_model_t *m, const char *master, opendss_names_t **names_p, char *err,
                   size_t err_len)
{
    if (!m->has_circuit) {
        err_set (err, err_len, "%s: no 'New Circuit' command: the source bus (feeder root) "
                               "is unknown", master);
        return NULL;
    }
    build_t b = {.m = m, .rep = m->rep, .o = m->opts, .master = master, .err = err,
                 .err_len = err_len};
    s_open_points (&b);
    area_t *area = NULL;
    if (s_components (&b) == 0 && s_merge_parallel (&b) == 0 && s_open_loops (&b) == 0
        && s_orient (&b) == 0 && s_reach (&b) == 0 && s_place (&b) == 0 && s_feeders (&b) == 0
        && s_patches (&b) == 0 && s_edges (&b) == 0 && (!names_p || s_names (&b) == 0)) {
        area = b.area;
        b.area = NULL;
        if (names_p) {
            *names_p = b.names;
            b.names = NULL;
        }
    }
    s_build_free (&b);
    return area;
}
