/*
 * dss_build.c - builds the study area from the circuit model (dss_build.h).
 * It joins elements into components between buses, gives coordinate-less
 * buses behind switches and transformers the coordinates of their other
 * side, merges parallel elements, opens loops, orients the tree by
 * breadth-first search from the source bus, assigns component kinds,
 * overhead/underground and lengths, lays the weather patches and fills the
 * area. docs/import-opendss.md states every rule for analysts.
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

enum { K_LINE = 0, K_SWITCH = 1, K_XFMR = 2 };

typedef struct {
    uint32_t a, b;       /* buses */
    int type;            /* K_LINE, K_SWITCH, K_XFMR */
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
    return DSS_ITEM (m->lines, dss_line_t, c->elem)->label;
}

static dss_where_t s_at (const dss_model_t *m, const comp_t *c)
{
    if (c->type == K_XFMR)
        return DSS_ITEM (m->xfmrs, dss_xfmr_t, c->elem)->at;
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

/* Everything the phases of one build share: the model and its report, the
 * components, the tree found over them, and the area and names being
 * filled. The phases run in the order dss_build calls them; each returns
 * 0, or -1 with the message in err. */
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
    uint32_t *parent, *deg, *adj_off, *adj, *node_of, *bus_of, *via, *load_count, *children;
    double *kv;
    uint32_t n_nodes, n_cust;
    double x0, y0, ps;   /* the patches' origin and side */
    uint32_t nx, ny;     /* patches along x and y */
    area_t *area;
    opendss_names_t *names;
} build_t;

static void s_build_free (build_t *b)
{
    free (b->comps);
    free (b->parent);
    free (b->deg);
    free (b->adj_off);
    free (b->adj);
    free (b->node_of);
    free (b->bus_of);
    free (b->via);
    free (b->load_count);
    free (b->children);
    free (b->kv);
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

/* Phase 1: open points from SwtControl, the normal state, else the present one. */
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
        char cls[64];
        const char *name;
        uint32_t li = DSS_NONE;
        if (dss_split_ref (s->obj, cls, sizeof cls, &name) == 0 && strcmp (cls, "line") == 0)
            li = strmap_get (&m->lines.map, name);
        if (li == DSS_NONE) {
            dss_model_warn (m, "%s:%d: %s: switched object '%s' is not a line; ignored", s->at.file,
                    s->at.line, s->label, s->obj);
            continue;
        }
        DSS_ITEM (m->lines, dss_line_t, li)->open = open;
    }
}

/* Phase 2a: a component per enabled, closed line or switch. */
static int s_line_comps (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    for (uint32_t i = 0; i < m->lines.n; i++) {
        dss_line_t *l = DSS_ITEM (m->lines, dss_line_t, i);
        if (!l->enabled) {
            rep->disabled++;
            continue;
        }
        if (l->is_switch)
            rep->switches++;
        else
            rep->lines++;
        for (int k = 0; k < 2; k++)
            if (l->bus[k] == DSS_NONE)
                return err_fail (b->err, b->err_len, "%s:%d: %s: bus%d is not given", l->at.file,
                                 l->at.line, l->label, k + 1);
        m->bus[l->bus[0]].referenced = m->bus[l->bus[1]].referenced = 1;
        if (l->open) {
            rep->open_points++;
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
    }
    return 0;
}

/* Phase 2b: a component per enabled, closed transformer and winding past
 * the first. */
static int s_xfmr_comps (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    for (uint32_t i = 0; i < m->xfmrs.n; i++) {
        dss_xfmr_t *x = DSS_ITEM (m->xfmrs, dss_xfmr_t, i);
        if (!x->enabled) {
            rep->disabled++;
            continue;
        }
        rep->transformers++;
        for (int w = 0; w < x->nw; w++) {
            if (x->bus[w] == DSS_NONE)
                return err_fail (b->err, b->err_len, "%s:%d: %s: winding %d has no bus",
                                 x->at.file, x->at.line, x->label, w + 1);
            m->bus[x->bus[w]].referenced = 1;
        }
        if (x->open) {
            rep->open_points++;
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

/* Phase 2c: loads per bus, and the buses anything refers to. */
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
    m->bus[m->circ_bus].referenced = 1;
    for (uint32_t i = 0; i < m->n_bus; i++)
        if (m->bus[i].referenced)
            rep->buses++;
    return 0;
}

/* Phase 2: components between buses, from lines, switches and transformers. */
static int s_components (build_t *b)
{
    if (s_line_comps (b) != 0 || s_xfmr_comps (b) != 0)
        return -1;
    return s_load_buses (b);
}

/* " (no Buscoords command was given)" when none was, for messages. */
static const char *s_no_coords_hint (const dss_model_t *m)
{
    return m->coords_given ? "" : " (no Buscoords command was given)";
}

/* Phase 3: switches and transformers are points in space: a bus only they
 * reach takes the coordinates of their other side. Then every bus in use
 * must have coordinates. */
static int s_coordinates (build_t *b)
{
    dss_model_t *m = b->m;
    for (int changed = 1; changed;) {
        changed = 0;
        for (uint32_t i = 0; i < b->n_comps; i++) {
            const comp_t *c = &b->comps[i];
            if (c->type == K_LINE)
                continue;
            dss_bus_t *ba = &m->bus[c->a], *bb = &m->bus[c->b];
            if (ba->has_xy != bb->has_xy) {
                dss_bus_t *to = ba->has_xy ? bb : ba, *from = ba->has_xy ? ba : bb;
                to->x = from->x;
                to->y = from->y;
                to->has_xy = to->inherited = 1;
                b->rep->buses_without_coords++;
                changed = 1;
            }
        }
    }
    for (uint32_t i = 0; i < b->n_comps; i++) {
        const comp_t *c = &b->comps[i];
        for (int k = 0; k < 2; k++) {
            uint32_t bus = k ? c->b : c->a;
            if (!m->bus[bus].has_xy) {
                dss_where_t at = s_at (m, c);
                return err_fail (b->err, b->err_len,
                                 "%s:%d: %s: %s '%s' has no coordinates in Buscoords%s", at.file,
                                 at.line, s_label (m, c),
                                 c->type == K_XFMR ? "winding bus" : k ? "bus2" : "bus1",
                                 m->bus[bus].name, s_no_coords_hint (m));
            }
        }
    }
    for (uint32_t i = 0; i < m->loads.n; i++) {
        dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, i);
        if (l->enabled && !m->bus[l->bus].has_xy)
            return err_fail (b->err, b->err_len,
                             "%s:%d: %s: bus1 '%s' has no coordinates in Buscoords%s", l->at.file,
                             l->at.line, l->label, m->bus[l->bus].name, s_no_coords_hint (m));
    }
    if (!m->bus[m->circ_bus].has_xy)
        return err_fail (b->err, b->err_len,
                         "%s:%d: %s: source bus '%s' has no coordinates in Buscoords%s",
                         m->circ_at.file, m->circ_at.line, m->circ_label,
                         m->bus[m->circ_bus].name, s_no_coords_hint (m));
    return 0;
}

/* Phase 4: parallel elements between the same two buses become one
 * component: a transformer wins over a line, a line over a switch; phases
 * add up. */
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
        static const int rank[3] = {1, 0, 2}; /* line, switch, transformer */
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

/* Phase 5: loops: a spanning forest that keeps lines and transformers
 * first, so that a loop is opened at one of its switches when it has one. */
static int s_open_loops (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    b->parent = malloc ((m->n_bus ? m->n_bus : 1) * sizeof *b->parent);
    if (!b->parent)
        return s_oom (b);
    for (uint32_t i = 0; i < m->n_bus; i++)
        b->parent[i] = i;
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

/* Phase 6: breadth-first search from the source bus over the kept
 * components: node numbers (node_of, bus_of), the component each node is
 * fed through (via) and each bus's voltage (kv). */
static int s_orient (build_t *b)
{
    dss_model_t *m = b->m;
    uint32_t nb = m->n_bus;
    b->deg = calloc (nb + 1, sizeof *b->deg);
    b->adj_off = calloc (nb + 1, sizeof *b->adj_off);
    b->node_of = malloc ((nb ? nb : 1) * sizeof *b->node_of);
    b->bus_of = malloc ((nb ? nb : 1) * sizeof *b->bus_of);
    b->via = malloc ((nb ? nb : 1) * sizeof *b->via);
    b->kv = calloc (nb ? nb : 1, sizeof *b->kv);
    if (!b->deg || !b->adj_off || !b->node_of || !b->bus_of || !b->via || !b->kv
        || s_adjacency (b) != 0)
        return s_oom (b);
    for (uint32_t i = 0; i < nb; i++)
        b->node_of[i] = DSS_NONE;
    uint32_t n_nodes = 0;
    b->node_of[m->circ_bus] = n_nodes;
    b->bus_of[n_nodes] = m->circ_bus;
    b->via[n_nodes] = DSS_NONE;
    b->kv[m->circ_bus] = m->circ_kv;
    n_nodes++;
    for (uint32_t q = 0; q < n_nodes; q++) {
        uint32_t u = b->bus_of[q];
        for (uint32_t k = b->adj_off[u]; k < b->adj_off[u + 1]; k++) {
            const comp_t *c = &b->comps[b->adj[k]];
            uint32_t v = c->a == u ? c->b : c->a;
            if (b->node_of[v] != DSS_NONE)
                continue;
            b->node_of[v] = n_nodes;
            b->bus_of[n_nodes] = v;
            b->via[n_nodes] = b->adj[k];
            b->kv[v] = c->type == K_XFMR ? (c->a == v ? c->kv_a : c->kv_b) : b->kv[u];
            n_nodes++;
        }
    }
    b->n_nodes = n_nodes;
    if (n_nodes < 2)
        return err_fail (b->err, b->err_len, "%s:%d: %s: the source bus '%s' is connected to no "
                         "line, switch or transformer", m->circ_at.file, m->circ_at.line,
                         m->circ_label, m->bus[m->circ_bus].name);
    for (uint32_t i = 0; i < nb; i++)
        if (m->bus[i].referenced && b->node_of[i] == DSS_NONE) {
            if (b->rep->unreachable_buses == 0)
                dss_model_warn (m, "bus '%s' is not connected to the source bus '%s'; it is "
                                   "dropped with everything on it", m->bus[i].name,
                                m->bus[m->circ_bus].name);
            b->rep->unreachable_buses++;
        }
    return 0;
}

/* Whether load l becomes a customer point: enabled, with customers, on a
 * bus connected to the source. */
static bool s_is_customer (const build_t *b, const dss_load_t *l)
{
    return l->enabled && b->node_of[l->bus] != DSS_NONE && l->numcust > 0;
}

/* Phase 7: customer points: one per load with customers, on a connected bus. */
static void s_count_customers (build_t *b)
{
    dss_model_t *m = b->m;
    opendss_report_t *rep = b->rep;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        const dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, i);
        if (!l->enabled)
            continue;
        if (b->node_of[l->bus] == DSS_NONE) {
            rep->dropped_loads++;
            rep->dropped_customers += (uint64_t) l->numcust;
            continue;
        }
        if (l->numcust > 0)
            b->n_cust++;
    }
    if (rep->dropped_loads)
        dss_model_warn (m, "%u loads (%llu customers) on buses not connected to the source "
                           "are dropped", rep->dropped_loads,
                        (unsigned long long) rep->dropped_customers);
}

/* Phase 8: the extent and the weather patches over it; allocates the area
 * and fills its nodes, patches, feeder root and depot. */
static int s_patches (build_t *b)
{
    const opendss_opts_t *o = b->o;
    const dss_model_t *m = b->m;
    double sx = o->coord_unit_m;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t n = 0; n < b->n_nodes; n++) {
        const dss_bus_t *bs = &m->bus[b->bus_of[n]];
        x0 = fmin (x0, bs->x * sx);
        y0 = fmin (y0, bs->y * sx);
        x1 = fmax (x1, bs->x * sx);
        y1 = fmax (y1, bs->y * sx);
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
                         b->master, x1 - x0, y1 - y0, fx * fy, sx);
    uint32_t nx = (uint32_t) fx, ny = (uint32_t) fy;
    b->x0 = x0;
    b->y0 = y0;
    b->ps = ps;
    b->nx = nx;
    b->ny = ny;

    area_t *area = b->area = area_new (b->n_nodes, b->n_nodes - 1, 1, b->n_cust, nx * ny, 1);
    if (!area)
        return s_oom (b);
    const char *aname = (o->name && *o->name) ? o->name : m->circ_name;
    snprintf (area->name, sizeof area->name, "%s", aname);
    area->srid = o->srid;
    for (uint32_t n = 0; n < b->n_nodes; n++) {
        const dss_bus_t *bs = &m->bus[b->bus_of[n]];
        area->node_x[n] = bs->x * sx;
        area->node_y[n] = bs->y * sx;
    }
    for (uint32_t iy = 0; iy < ny; iy++)
        for (uint32_t ix = 0; ix < nx; ix++) {
            double *box = area->patch_box + 4 * ((size_t) iy * nx + ix);
            box[0] = x0 + ix * ps;
            box[1] = y0 + iy * ps;
            box[2] = x0 + (ix + 1) * ps;
            box[3] = y0 + (iy + 1) * ps;
        }
    area->feeder_root[0] = 0;
    area->depot_x[0] = area->node_x[0];
    area->depot_y[0] = area->node_y[0];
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
        return (b->load_count[b->bus_of[n]] > 0 && b->children[n] == 0) ? KIND_SERVICE
                                                                        : KIND_SECONDARY;
    return phases >= 3 ? KIND_PRIMARY : KIND_LATERAL;
}

/* Edge n - 1, into node n: its ends, kind, construction, length and patch. */
static void s_fill_edge (build_t *b, uint32_t n)
{
    const dss_model_t *m = b->m;
    const opendss_opts_t *o = b->o;
    area_t *area = b->area;
    uint32_t e = n - 1;
    const comp_t *c = &b->comps[b->via[n]];
    uint32_t down = b->bus_of[n], up = c->a == down ? c->b : c->a;
    area->edge_from[e] = b->node_of[up];
    area->edge_to[e] = n;
    area->edge_feeder[e] = 0;
    int lv = b->kv[down] < o->lv_kv;
    int kind, ug = -1;
    double len = NAN;
    if (c->type == K_XFMR) {
        kind = lv ? KIND_SECONDARY : c->phases >= 3 ? KIND_PRIMARY : KIND_LATERAL;
    } else {
        const dss_line_t *l = DSS_ITEM (m->lines, dss_line_t, c->elem);
        kind = s_line_kind (b, l, n, lv, c->phases);
        ug = s_line_ug (m, l);
        len = s_line_length_m (m, l);
    }
    if (ug < 0) {
        /* No evidence: a switch or transformer is built like the component
         * that feeds it (edge from-1 ends at node from, and was filled
         * before this one); anything else takes the user's default. */
        uint32_t from = area->edge_from[e];
        ug = (c->type != K_LINE && from > 0) ? !area->edge_overhead[from - 1]
                                             : o->underground_default;
    }
    if (!isfinite (len))
        len = hypot (area->node_x[n] - area->node_x[area->edge_from[e]],
                     area->node_y[n] - area->node_y[area->edge_from[e]]);
    area->edge_kind[e] = (uint8_t) kind;
    area->edge_overhead[e] = (uint8_t) !ug;
    area->edge_veg[e] = ug ? 0.0f : (float) o->veg_overhead;
    area->edge_length[e] = len;
    double mx = 0.5 * (area->node_x[n] + area->node_x[area->edge_from[e]]);
    double my = 0.5 * (area->node_y[n] + area->node_y[area->edge_from[e]]);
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

/* Phase 9: the edges, with children per node for the "LV line ending at
 * a load" service rule; then the customer points, and the area checked. */
static int s_edges (build_t *b)
{
    const dss_model_t *m = b->m;
    area_t *area = b->area;
    b->children = calloc (b->n_nodes, sizeof *b->children);
    if (!b->children)
        return s_oom (b);
    for (uint32_t n = 1; n < b->n_nodes; n++) {
        const comp_t *c = &b->comps[b->via[n]];
        uint32_t up = c->a == b->bus_of[n] ? c->b : c->a;
        b->children[b->node_of[up]]++;
    }
    for (uint32_t n = 1; n < b->n_nodes; n++)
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
    names->edge_name = calloc (n_nodes, sizeof (char *));
    names->cust_name = calloc (n_cust ? n_cust : 1, sizeof (char *));
    if (!names->node_name || !names->edge_name || !names->cust_name)
        return s_oom (b);
    names->n_nodes = n_nodes;
    names->n_edges = n_nodes - 1;
    names->n_customers = n_cust;
    for (uint32_t n = 0; n < n_nodes; n++)
        if (!(names->node_name[n] = strdup (m->bus[b->bus_of[n]].name)))
            return s_oom (b);
    for (uint32_t n = 1; n < n_nodes; n++)
        if (!(names->edge_name[n - 1] = s_elem_name (s_label (m, &b->comps[b->via[n]]))))
            return s_oom (b);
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
    if (s_components (&b) == 0 && s_coordinates (&b) == 0 && s_merge_parallel (&b) == 0
        && s_open_loops (&b) == 0 && s_orient (&b) == 0) {
        s_count_customers (&b);
        if (s_patches (&b) == 0 && s_edges (&b) == 0 && (!names_p || s_names (&b) == 0)) {
            area = b.area;
            b.area = NULL;
            if (names_p) {
                *names_p = b.names;
                b.names = NULL;
            }
        }
    }
    s_build_free (&b);
    return area;
}
