/*
 * flood.c - the coupled power-flooding layer of one episode (see flood.h,
 * MODEL.md 7, and docs/flood.md for every choice made here).
 *
 * Per study area (flood_new): one GEOS context, the conduit linestrings and
 * their bounding boxes, an STRtree over the conduits and one over the
 * customers (items are array index + 1), and for every pump its upstream
 * conduits sorted by the upstream distance from the pump to the conduit's
 * downstream end (Dijkstra on the reversed sewer graph), so that a front
 * reaching `reach` metres holds exactly a prefix of that list.
 *
 * Per episode (flood_run), at hour marks t = t_first, t_first + 1, ...:
 *   1. pumps: in pump order, a pump down long enough advances its front
 *      (one draw) and holds the new prefix of its list; a pump powered
 *      again releases its prefix and its front resets to 0;
 *   2. conduits, in ascending id: a newly reached conduit enters at radius
 *      0; a held one grows (one draw) up to r_max; an unheld one shrinks
 *      (one draw) and leaves the flood set at radius <= 0;
 *   3. the polygon: conduits held at r_max are "stable" and live in a
 *      cached union; only the buffers of the other flooded conduits are
 *      unioned each hour and then unioned with the cache. A stable conduit
 *      that starts to recede invalidates the cache: it is rebuilt locally
 *      (inside a box around the receding conduits, with the conduit STRtree
 *      naming the stable conduits that reach into the box) when few stable
 *      conduits are near them, else from all stable conduits;
 *   4. customers: the customer STRtree is queried with each polygon part's
 *      envelope and candidates are tested against the prepared polygon.
 * An hour in which no radius changed reuses the previous polygon and
 * counts. An episode in which no pump is down long enough for a front does
 * no stepping and no GEOS work.
 */
#include "flood.h"
#include "errmsg.h"
#include "vec.h"

#include <geos_c.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Segments per quarter circle of the conduit buffers: 4 keeps the polygons
 * small (a round end is a half 16-gon, 2.6 % smaller than the true circle's
 * area), which matters more for the cost of the unions than the exact
 * shape of a flood whose radius is itself a rough U(30, 60) m per hour. */
#define FLOOD_QUADSEGS 4

/* Conduit flags. */
#define F_IN_SET 1u  /* in the flood set (radius >= 0) */
#define F_STABLE 2u  /* held at r_max, its buffer is in the stable cache */
#define F_NEW 4u     /* reached this hour, enters the set at radius 0 */

struct flood_t {
    const area_t *area;
    GEOSContextHandle_t ctx;
    char gmsg[256];           /* last GEOS error message */
    GEOSWKBWriter *wkb;

    uint32_t nc, np, ncust;
    GEOSGeometry **line;      /* conduit linestrings */
    double *bbox;             /* 4 per conduit: x0, y0, x1, y1 */
    GEOSSTRtree *ctree, *utree;

    uint32_t *up_off;         /* np + 1 offsets into up_c / up_d */
    uint32_t *up_c;
    double *up_d;

    GEOSGeometry **rbuf;      /* buffer at rbuf_r of a conduit, lazily made */
    double rbuf_r;

    /* per conduit, per episode */
    double *radius;           /* < 0 when not in the flood set */
    uint32_t *hold;           /* active fronts holding the conduit */
    uint8_t *flag;
    uint32_t *set, n_set;     /* flood set, ascending ids */
    uint32_t *set2;           /* scratch for the merge with newc */
    uint32_t *newc, n_new;
    uint32_t *leave, n_leave; /* stable conduits that started to recede */
    uint32_t *add, n_add;     /* conduits that became stable */
    uint32_t n_stable;

    /* per pump, per episode */
    double *reach;
    uint32_t *k;              /* held prefix length */
    uint32_t *cur;            /* interval cursor */
    int64_t *front_iv;        /* interval of the active front, -1 when none */

    /* per customer */
    uint32_t *stamp, stamp_now;
    uint8_t *cflag;
    uint32_t *fl, n_fl;       /* customers flooded at some hour */
    uint32_t *cand, n_cand;
    size_t cand_cap;
    int cand_oom;

    /* scratch */
    GEOSGeometry **gv;
    size_t gv_cap;
    uint32_t *q, n_q;
    size_t q_cap;
    int q_oom;

    flood_observer_fn *obs;
    void *obs_arg;
    flood_stats_t st;
};

static void s_geos_error (const char *msg, void *arg)
{
    flood_t *self = arg;
    snprintf (self->gmsg, sizeof self->gmsg, "%s", msg);
}

static void s_geos_notice (const char *msg, void *arg)
{
    (void) msg;
    (void) arg;
}

/* Writes "flood: <what>: <GEOS message>" to err. */
static int s_gfail (flood_t *self, char *err, size_t err_len, const char *what)
{
    return err_fail (err, err_len, "flood: %s failed: %s", what,
                     self->gmsg[0] ? self->gmsg : "no message from GEOS");
}

void flood_result_free (flood_result_t *r)
{
    if (!r)
        return;
    free (r->peak_wkb);
    free (r->flooded);
    memset (r, 0, sizeof *r);
}

void flood_set_observer (flood_t *self, flood_observer_fn *fn, void *arg)
{
    self->obs = fn;
    self->obs_arg = arg;
}

void flood_stats (const flood_t *self, flood_stats_t *out)
{
    *out = self->st;
}

/* ---- construction ----------------------------------------------------- */

static int s_check_sewer (const area_t *a, char *err, size_t err_len)
{
    if (a->n_conduits == 0 || !a->conduit_from || !a->conduit_to || !a->conduit_length
        || !a->conduit_vert || !a->vert_x || !a->vert_y) {
        return err_fail (err, err_len, "flood: the study area %s has no sewer layer", a->name);
    }
    if (a->n_pumps > 0 && (!a->pump_node || !a->pump_power_node))
        return err_fail (err, err_len,
                         "flood: the sewer layer has %u pumps but no pump arrays", a->n_pumps);
    if (a->conduit_vert[0] != 0 || a->conduit_vert[a->n_conduits] != a->n_vertices)
        return err_fail (err, err_len,
                         "flood: conduit vertex offsets must run from 0 to n_vertices (%u)",
                         a->n_vertices);
    for (uint32_t c = 0; c < a->n_conduits; c++) {
        if (a->conduit_from[c] >= a->n_sewer_nodes || a->conduit_to[c] >= a->n_sewer_nodes)
            return err_fail (err, err_len,
                             "flood: conduit %u has an end outside the %u sewer nodes",
                             c, a->n_sewer_nodes);
        if (a->conduit_vert[c + 1] < a->conduit_vert[c] + 2 || a->conduit_vert[c + 1] > a->n_vertices)
            return err_fail (err, err_len, "flood: conduit %u needs at least two vertices", c);
        if (!(a->conduit_length[c] > 0.0) || !isfinite (a->conduit_length[c]))
            return err_fail (err, err_len,
                             "flood: conduit %u has length %g, need a finite length > 0",
                             c, a->conduit_length[c]);
    }
    for (uint32_t p = 0; p < a->n_pumps; p++)
        if (a->pump_node[p] >= a->n_sewer_nodes || a->pump_power_node[p] >= a->n_nodes)
            return err_fail (err, err_len,
                             "flood: pump %u sits on sewer node %u or is fed from power "
                             "node %u, out of range", p, a->pump_node[p], a->pump_power_node[p]);
    return 0;
}

typedef struct {
    double d;
    uint32_t v;
} heap_item_t;

static void s_heap_push (heap_item_t *h, uint32_t *n, double d, uint32_t v)
{
    uint32_t i = (*n)++;
    while (i > 0) {
        uint32_t p = (i - 1) / 2;
        if (h[p].d < d || (h[p].d == d && h[p].v <= v))
            break;
        h[i] = h[p];
        i = p;
    }
    h[i].d = d;
    h[i].v = v;
}

static heap_item_t s_heap_pop (heap_item_t *h, uint32_t *n)
{
    heap_item_t top = h[0], x = h[--(*n)];
    uint32_t i = 0;
    for (;;) {
        uint32_t l = 2 * i + 1, r = l + 1, m = i;
        heap_item_t best = x;
        if (l < *n && (h[l].d < best.d || (h[l].d == best.d && h[l].v < best.v))) {
            m = l;
            best = h[l];
        }
        if (r < *n && (h[r].d < best.d || (h[r].d == best.d && h[r].v < best.v)))
            m = r;
        if (m == i)
            break;
        h[i] = h[m];
        i = m;
    }
    if (*n > 0)
        h[i] = x;
    return top;
}

typedef struct {
    double d;
    uint32_t c;
} up_item_t;

static int s_up_cmp (const void *a, const void *b)
{
    const up_item_t *x = a, *y = b;
    if (x->d != y->d)
        return x->d < y->d ? -1 : 1;
    return x->c < y->c ? -1 : x->c > y->c;
}

/* For every pump, the conduits upstream of it with the distance from the
 * pump to each one's downstream end, by Dijkstra over the reversed graph
 * (node -> conduits ending there -> their upstream nodes). The front walks
 * through other pumps' wet wells: an upstream pump that runs still lifts
 * water into the backed-up line. */
static int s_build_upstream (flood_t *self, char *err, size_t err_len)
{
    const area_t *a = self->area;
    uint32_t nn = a->n_sewer_nodes, nc = a->n_conduits;
    int rc = -1;
    uint32_t *in_off = calloc ((size_t) nn + 1, sizeof *in_off);
    uint32_t *in_c = malloc ((size_t) nc * sizeof *in_c);
    double *dist = malloc ((size_t) (nn ? nn : 1) * sizeof *dist);
    uint8_t *done = calloc (nn ? nn : 1, 1);
    uint32_t *touched = malloc ((size_t) (nn ? nn : 1) * sizeof *touched);
    heap_item_t *heap = malloc ((size_t) (nc + 1) * sizeof *heap);
    up_item_t *items = malloc ((size_t) nc * sizeof *items);
    size_t cap = 0, len = 0;
    self->up_off = calloc ((size_t) self->np + 1, sizeof *self->up_off);
    if (!in_off || !in_c || !dist || !done || !touched || !heap || !items || !self->up_off)
        goto oom;
    for (uint32_t c = 0; c < nc; c++)
        in_off[a->conduit_to[c] + 1]++;
    for (uint32_t v = 0; v < nn; v++)
        in_off[v + 1] += in_off[v];
    {
        uint32_t *fill = malloc ((size_t) (nn ? nn : 1) * sizeof *fill);
        if (!fill)
            goto oom;
        memcpy (fill, in_off, (size_t) nn * sizeof *fill);
        for (uint32_t c = 0; c < nc; c++)
            in_c[fill[a->conduit_to[c]]++] = c;
        free (fill);
    }
    for (uint32_t v = 0; v < nn; v++)
        dist[v] = INFINITY;
    for (uint32_t p = 0; p < self->np; p++) {
        uint32_t n_items = 0, n_heap = 0, n_touched = 0;
        uint32_t s = a->pump_node[p];
        dist[s] = 0.0;
        touched[n_touched++] = s;
        s_heap_push (heap, &n_heap, 0.0, s);
        while (n_heap > 0) {
            heap_item_t it = s_heap_pop (heap, &n_heap);
            if (done[it.v] || it.d > dist[it.v])
                continue;
            done[it.v] = 1;
            for (uint32_t j = in_off[it.v]; j < in_off[it.v + 1]; j++) {
                uint32_t c = in_c[j], u = a->conduit_from[c];
                items[n_items].d = it.d;
                items[n_items].c = c;
                n_items++;
                double nd = it.d + a->conduit_length[c];
                if (nd < dist[u]) {
                    if (dist[u] == INFINITY)
                        touched[n_touched++] = u;
                    dist[u] = nd;
                    /* Each conduit relaxes at most once per pump, so the
                     * heap never holds more than nc + 1 entries. */
                    s_heap_push (heap, &n_heap, nd, u);
                }
            }
        }
        for (uint32_t j = 0; j < n_touched; j++) {
            dist[touched[j]] = INFINITY;
            done[touched[j]] = 0;
        }
        qsort (items, n_items, sizeof *items, s_up_cmp);
        const vec_item_t lists[] = {VEC_ITEM (self->up_c), VEC_ITEM (self->up_d)};
        if (vec_reserve_all (&cap, len + n_items, lists, 2) != 0)
            goto oom;
        for (uint32_t j = 0; j < n_items; j++) {
            self->up_c[len + j] = items[j].c;
            self->up_d[len + j] = items[j].d;
        }
        len += n_items;
        self->up_off[p + 1] = (uint32_t) len;
    }
    rc = 0;
    goto done;
oom:
    err_set (err, err_len, "flood: out of memory for the upstream lists of %u pumps", self->np);
done:
    free (in_off);
    free (in_c);
    free (dist);
    free (done);
    free (touched);
    free (heap);
    free (items);
    return rc;
}

/* The per-conduit, per-pump and per-customer arrays, and the WKB writer.
 * Returns 0, or -1 with a message in err. */
static int s_alloc (flood_t *self, char *err, size_t err_len)
{
    size_t nc = self->nc, np = self->np ? self->np : 1, nu = self->ncust ? self->ncust : 1;
    self->line = calloc (nc, sizeof *self->line);
    self->rbuf = calloc (nc, sizeof *self->rbuf);
    self->bbox = malloc (4 * nc * sizeof *self->bbox);
    self->radius = malloc (nc * sizeof *self->radius);
    self->hold = calloc (nc, sizeof *self->hold);
    self->flag = calloc (nc, 1);
    self->set = malloc (nc * sizeof (uint32_t));
    self->set2 = malloc (nc * sizeof (uint32_t));
    self->newc = malloc (nc * sizeof (uint32_t));
    self->leave = malloc (nc * sizeof (uint32_t));
    self->add = malloc (nc * sizeof (uint32_t));
    self->reach = calloc (np, sizeof *self->reach);
    self->k = calloc (np, sizeof *self->k);
    self->cur = calloc (np, sizeof *self->cur);
    self->front_iv = malloc (np * sizeof *self->front_iv);
    self->stamp = calloc (nu, sizeof *self->stamp);
    self->cflag = calloc (nu, 1);
    self->fl = malloc (nu * sizeof *self->fl);
    self->wkb = GEOSWKBWriter_create_r (self->ctx);
    if (!self->line || !self->rbuf || !self->bbox || !self->radius || !self->hold || !self->flag
        || !self->set || !self->set2 || !self->newc || !self->leave || !self->add || !self->reach
        || !self->k || !self->cur || !self->front_iv || !self->stamp || !self->cflag || !self->fl
        || !self->wkb)
        return err_fail (err, err_len, "flood: out of memory for %u conduits and %u customers",
                         self->nc, self->ncust);
    /* WKB as PostGIS reads it, the same bytes on every machine. */
    GEOSWKBWriter_setOutputDimension_r (self->ctx, self->wkb, 2);
    GEOSWKBWriter_setByteOrder_r (self->ctx, self->wkb, GEOS_WKB_NDR);
    GEOSWKBWriter_setIncludeSRID_r (self->ctx, self->wkb, 0);
    for (uint32_t c = 0; c < self->nc; c++)
        self->radius[c] = -1.0;
    for (uint32_t p = 0; p < np; p++)
        self->front_iv[p] = -1;
    return 0;
}

/* Conduit c's linestring, checked valid, its bounding box, and its entry
 * in the conduit STRtree. */
static int s_add_conduit (flood_t *self, uint32_t c, char *err, size_t err_len)
{
    const area_t *area = self->area;
    uint32_t v0 = area->conduit_vert[c], nv = area->conduit_vert[c + 1] - v0;
    GEOSCoordSequence *seq = GEOSCoordSeq_create_r (self->ctx, nv, 2);
    if (!seq)
        return s_gfail (self, err, err_len, "coordinate sequence");
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t j = 0; j < nv; j++) {
        double x = area->vert_x[v0 + j], y = area->vert_y[v0 + j];
        if (!isfinite (x) || !isfinite (y)) {
            GEOSCoordSeq_destroy_r (self->ctx, seq);
            return err_fail (err, err_len, "flood: conduit %u has a non-finite vertex", c);
        }
        GEOSCoordSeq_setXY_r (self->ctx, seq, j, x, y);
        x0 = fmin (x0, x);
        y0 = fmin (y0, y);
        x1 = fmax (x1, x);
        y1 = fmax (y1, y);
    }
    self->bbox[4 * c + 0] = x0;
    self->bbox[4 * c + 1] = y0;
    self->bbox[4 * c + 2] = x1;
    self->bbox[4 * c + 3] = y1;
    self->line[c] = GEOSGeom_createLineString_r (self->ctx, seq);
    if (!self->line[c])
        return s_gfail (self, err, err_len, "conduit linestring");
    char valid = GEOSisValid_r (self->ctx, self->line[c]);
    if (valid != 1)
        return err_fail (err, err_len, "flood: conduit %u is not a valid linestring%s%s", c,
                         valid == 2 ? ": " : " (fewer than two distinct vertices)",
                         valid == 2 ? self->gmsg : "");
    GEOSSTRtree_insert_r (self->ctx, self->ctree, self->line[c], (void *) (uintptr_t) (c + 1));
    return 0;
}

/* The customer STRtree. The tree copies each envelope (GEOS >= 3.9), so a
 * customer's point lives only while it is inserted: 300,000 GEOS points
 * would cost tens of megabytes per worker for nothing. */
static int s_add_customers (flood_t *self, char *err, size_t err_len)
{
    const area_t *area = self->area;
    for (uint32_t i = 0; i < self->ncust; i++) {
        if (!isfinite (area->cust_x[i]) || !isfinite (area->cust_y[i]))
            return err_fail (err, err_len, "flood: customer %u has a non-finite position", i);
        GEOSGeometry *pt = GEOSGeom_createPointFromXY_r (self->ctx, area->cust_x[i],
                                                         area->cust_y[i]);
        if (!pt)
            return s_gfail (self, err, err_len, "customer point");
        GEOSSTRtree_insert_r (self->ctx, self->utree, pt, (void *) (uintptr_t) (i + 1));
        GEOSGeom_destroy_r (self->ctx, pt);
    }
    return 0;
}

flood_t *flood_new (const area_t *area, char *err, size_t err_len)
{
    if (s_check_sewer (area, err, err_len) != 0)
        return NULL;
    flood_t *self = calloc (1, sizeof *self);
    if (!self) {
        err_set (err, err_len, "flood: out of memory");
        return NULL;
    }
    self->area = area;
    self->nc = area->n_conduits;
    self->np = area->n_pumps;
    self->ncust = area->n_customers;
    self->ctx = GEOS_init_r ();
    if (!self->ctx) {
        err_set (err, err_len, "flood: GEOS_init_r failed");
        goto fail;
    }
    GEOSContext_setErrorMessageHandler_r (self->ctx, s_geos_error, self);
    GEOSContext_setNoticeMessageHandler_r (self->ctx, s_geos_notice, self);
    if (s_alloc (self, err, err_len) != 0)
        goto fail;
    self->ctree = GEOSSTRtree_create_r (self->ctx, 10);
    self->utree = GEOSSTRtree_create_r (self->ctx, 10);
    if (!self->ctree || !self->utree) {
        s_gfail (self, err, err_len, "STRtree creation");
        goto fail;
    }
    for (uint32_t c = 0; c < self->nc; c++)
        if (s_add_conduit (self, c, err, err_len) != 0)
            goto fail;
    if (s_add_customers (self, err, err_len) != 0 || s_build_upstream (self, err, err_len) != 0)
        goto fail;
    return self;
fail:
    flood_destroy (&self);
    return NULL;
}

static void s_free_rbuf (flood_t *self)
{
    for (uint32_t c = 0; c < self->nc; c++)
        if (self->rbuf[c]) {
            GEOSGeom_destroy_r (self->ctx, self->rbuf[c]);
            self->rbuf[c] = NULL;
        }
}

void flood_destroy (flood_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    flood_t *self = *self_p;
    if (self->ctx) {
        if (self->ctree)
            GEOSSTRtree_destroy_r (self->ctx, self->ctree);
        if (self->utree)
            GEOSSTRtree_destroy_r (self->ctx, self->utree);
        if (self->line)
            for (uint32_t c = 0; c < self->nc; c++)
                if (self->line[c])
                    GEOSGeom_destroy_r (self->ctx, self->line[c]);
        if (self->rbuf)
            s_free_rbuf (self);
        if (self->wkb)
            GEOSWKBWriter_destroy_r (self->ctx, self->wkb);
        GEOS_finish_r (self->ctx);
    }
    free (self->line);
    free (self->rbuf);
    free (self->bbox);
    free (self->up_off);
    free (self->up_c);
    free (self->up_d);
    free (self->radius);
    free (self->hold);
    free (self->flag);
    free (self->set);
    free (self->set2);
    free (self->newc);
    free (self->leave);
    free (self->add);
    free (self->reach);
    free (self->k);
    free (self->cur);
    free (self->front_iv);
    free (self->stamp);
    free (self->cflag);
    free (self->fl);
    free (self->cand);
    free (self->gv);
    free (self->q);
    free (self);
    *self_p = NULL;
}

/* ---- configuration ---------------------------------------------------- */

int flood_check_config (const config_t *cfg, char *err, size_t err_len)
{
    const struct {
        const char *name;
        double v, lo;
        int strict;
    } f[] = {
        {"flood_delay_h", cfg->flood_delay_h, 0.0, 0},
        {"front_min_m", cfg->front_min_m, 0.0, 0},
        {"front_extra_m", cfg->front_extra_m, 0.0, 0},
        {"grow_min_m", cfg->grow_min_m, 0.0, 0},
        {"grow_max_m", cfg->grow_max_m, 0.0, 0},
        {"r_max_m", cfg->r_max_m, 0.0, 1},
        {"shrink_min_m", cfg->shrink_min_m, 0.0, 1},
        {"shrink_max_m", cfg->shrink_max_m, 0.0, 1},
    };
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++)
        if (!isfinite (f[i].v) || (f[i].strict ? !(f[i].v > f[i].lo) : !(f[i].v >= f[i].lo)))
            return err_fail (err, err_len, "%s.%s: must be a finite number %s 0, got %g", cfg->name,
                             f[i].name, f[i].strict ? ">" : ">=", f[i].v);
    if (cfg->grow_max_m < cfg->grow_min_m)
        return err_fail (err, err_len,
                         "%s.grow_max_m: must be >= grow_min_m (%g), got %g", cfg->name,
                         cfg->grow_min_m, cfg->grow_max_m);
    if (cfg->shrink_max_m < cfg->shrink_min_m)
        return err_fail (err, err_len,
                         "%s.shrink_max_m: must be >= shrink_min_m (%g), got %g", cfg->name,
                         cfg->shrink_min_m, cfg->shrink_max_m);
    return 0;
}

/* ---- one episode ------------------------------------------------------ */

/* Clears every per-episode mark a run may have left, also after an error. */
static void s_episode_reset (flood_t *self)
{
    for (uint32_t i = 0; i < self->n_set; i++) {
        self->radius[self->set[i]] = -1.0;
        self->flag[self->set[i]] = 0;
    }
    for (uint32_t i = 0; i < self->n_new; i++) {
        self->radius[self->newc[i]] = -1.0;
        self->flag[self->newc[i]] = 0;
    }
    for (uint32_t p = 0; p < self->np; p++) {
        for (uint32_t j = 0; j < self->k[p]; j++)
            self->hold[self->up_c[self->up_off[p] + j]] = 0;
        self->k[p] = 0;
        self->reach[p] = 0.0;
        self->cur[p] = 0;
        self->front_iv[p] = -1;
    }
    for (uint32_t i = 0; i < self->n_fl; i++)
        self->cflag[self->fl[i]] = 0;
    self->n_set = self->n_new = self->n_leave = self->n_add = self->n_stable = self->n_fl = 0;
}

static void s_release_front (flood_t *self, uint32_t p)
{
    const uint32_t *uc = self->up_c + self->up_off[p];
    for (uint32_t j = 0; j < self->k[p]; j++)
        self->hold[uc[j]]--;
    self->k[p] = 0;
    self->reach[p] = 0.0;
    self->front_iv[p] = -1;
}

static int s_u32_cmp (const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *) a, y = *(const uint32_t *) b;
    return x < y ? -1 : x > y;
}

/* Step 1 for pump p at hour mark t: is it down, since when, and does its
 * front advance? */
static void s_step_pump (flood_t *self, uint32_t p, double t, const interval_t *iv, uint32_t n,
                       const config_t *cfg, rng_t *rng)
{
    uint32_t c = self->cur[p];
    while (c < n && iv[c].end <= t)
        c++;
    self->cur[p] = c;
    bool active = c < n && iv[c].start <= t && t - iv[c].start >= cfg->flood_delay_h;
    if (!active) {
        if (self->front_iv[p] >= 0)
            s_release_front (self, p);
        return;
    }
    if (self->front_iv[p] != (int64_t) c) {
        /* A new outage of the pump (the intervals are merged, so power came
         * back in between): a fresh front from the wet well. */
        if (self->front_iv[p] >= 0)
            s_release_front (self, p);
        self->front_iv[p] = c;
    }
    self->reach[p] += cfg->front_min_m + rng_range (rng, 0.0, cfg->front_extra_m);
    const uint32_t *uc = self->up_c + self->up_off[p];
    const double *ud = self->up_d + self->up_off[p];
    uint32_t len = self->up_off[p + 1] - self->up_off[p];
    while (self->k[p] < len && ud[self->k[p]] <= self->reach[p]) {
        uint32_t cc = uc[self->k[p]++];
        self->hold[cc]++;
        if (!(self->flag[cc] & (F_IN_SET | F_NEW))) {
            self->flag[cc] = F_NEW;
            self->newc[self->n_new++] = cc;
        }
    }
}

/* Step 2: radii in ascending conduit id, one draw per changing conduit.
 * Returns whether the polygon can have changed. */
static bool s_step_conduits (flood_t *self, const config_t *cfg, rng_t *rng)
{
    bool changed = false;
    qsort (self->newc, self->n_new, sizeof *self->newc, s_u32_cmp);
    uint32_t i = 0, j = 0, m = 0;
    while (i < self->n_set || j < self->n_new)
        self->set2[m++] = (j >= self->n_new || (i < self->n_set && self->set[i] < self->newc[j]))
                              ? self->set[i++] : self->newc[j++];
    self->n_new = 0;
    self->n_leave = self->n_add = 0;
    uint32_t n = 0;
    const double rmax = cfg->r_max_m;
    for (uint32_t a = 0; a < m; a++) {
        uint32_t c = self->set2[a];
        double r = self->radius[c];
        if (self->flag[c] & F_NEW) {
            self->flag[c] = F_IN_SET;
            self->radius[c] = 0.0;
        } else if (self->hold[c] > 0) {
            if (r < rmax) {
                double nr = fmin (rmax, r + rng_range (rng, cfg->grow_min_m, cfg->grow_max_m));
                if (nr != r)
                    changed = true;
                self->radius[c] = nr;
                if (nr >= rmax) {
                    self->flag[c] |= F_STABLE;
                    self->add[self->n_add++] = c;
                }
            }
        } else {
            double nr = r - rng_range (rng, cfg->shrink_min_m, cfg->shrink_max_m);
            if (r > 0.0)
                changed = true;
            if (self->flag[c] & F_STABLE) {
                self->flag[c] &= (uint8_t) ~F_STABLE;
                self->leave[self->n_leave++] = c;
                self->n_stable--;
            }
            if (nr <= 0.0) {
                self->radius[c] = -1.0;
                self->flag[c] = 0;
                continue;
            }
            self->radius[c] = nr;
        }
        self->set[n++] = c;
    }
    self->n_set = n;
    return changed;
}

static GEOSGeometry *s_buffer_of (flood_t *self, uint32_t c, double r)
{
    self->st.buffers++;
    return GEOSBuffer_r (self->ctx, self->line[c], r, FLOOD_QUADSEGS);
}

/* The r_max buffer of conduit c, made once per r_max and kept (a clone is
 * cheaper than a buffer). */
static GEOSGeometry *s_rmax_clone (flood_t *self, uint32_t c, double rmax)
{
    if (self->rbuf_r != rmax) {
        s_free_rbuf (self);
        self->rbuf_r = rmax;
    }
    if (!self->rbuf[c] && !(self->rbuf[c] = s_buffer_of (self, c, rmax)))
        return NULL;
    return GEOSGeom_clone_r (self->ctx, self->rbuf[c]);
}

/* Union of n geometries in self->gv, which it takes. NULL for
 * n = 0 without an error; on error NULL with gmsg set, *ok = 0. */
static GEOSGeometry *s_union_gv (flood_t *self, uint32_t n, int *ok)
{
    if (n == 0)
        return NULL;
    if (n == 1)
        return self->gv[0];
    GEOSGeometry *coll = GEOSGeom_createCollection_r (self->ctx, GEOS_GEOMETRYCOLLECTION, self->gv, n);
    if (!coll) {
        /* GEOS owns the members whatever the outcome. */
        *ok = 0;
        return NULL;
    }
    self->st.unions++;
    GEOSGeometry *u = GEOSUnaryUnion_r (self->ctx, coll);
    GEOSGeom_destroy_r (self->ctx, coll);
    if (!u)
        *ok = 0;
    return u;
}

/* Binary union that takes both operands (either may be NULL). */
static GEOSGeometry *s_union2 (flood_t *self, GEOSGeometry *a, GEOSGeometry *b, int *ok)
{
    if (!a)
        return b;
    if (!b)
        return a;
    self->st.unions++;
    GEOSGeometry *u = GEOSUnion_r (self->ctx, a, b);
    GEOSGeom_destroy_r (self->ctx, a);
    GEOSGeom_destroy_r (self->ctx, b);
    if (!u)
        *ok = 0;
    return u;
}

/* The union of the r_max buffers of the given conduits. */
static GEOSGeometry *s_union_rmax (flood_t *self, const uint32_t *cs, uint32_t n, double rmax, int *ok)
{
    if (VEC_RESERVE (self->gv, self->gv_cap, n) != 0) {
        snprintf (self->gmsg, sizeof self->gmsg, "out of memory");
        *ok = 0;
        return NULL;
    }
    for (uint32_t i = 0; i < n; i++)
        if (!(self->gv[i] = s_rmax_clone (self, cs[i], rmax))) {
            for (uint32_t j = 0; j < i; j++)
                GEOSGeom_destroy_r (self->ctx, self->gv[j]);
            *ok = 0;
            return NULL;
        }
    return s_union_gv (self, n, ok);
}

static void s_q_push (void *item, void *arg)
{
    flood_t *self = arg;
    if (VEC_RESERVE (self->q, self->q_cap, (size_t) self->n_q + 1) != 0) {
        self->q_oom = 1;
        return;
    }
    self->q[self->n_q++] = (uint32_t) ((uintptr_t) item - 1);
}

/* The stable cache after some stable conduits started to recede (they no
 * longer carry F_STABLE). Inside box B around their r_max buffers the
 * union is rebuilt from the stable conduits whose buffers reach into B
 * (the conduit STRtree names them); outside B it cannot have changed, since
 * the receding buffers lie inside B. When those conduits are a large share
 * of the stable set the local rebuild would not save work, and the whole
 * cache is rebuilt instead. Takes *cache and replaces it. */
static int s_rebuild_cache (flood_t *self, GEOSGeometry **cache, double rmax)
{
    int ok = 1;
    if (self->n_stable == 0) {
        if (*cache)
            GEOSGeom_destroy_r (self->ctx, *cache);
        *cache = NULL;
        return 0;
    }
    const double m = rmax + 1.0;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t i = 0; i < self->n_leave; i++) {
        const double *b = self->bbox + 4 * self->leave[i];
        x0 = fmin (x0, b[0] - m);
        y0 = fmin (y0, b[1] - m);
        x1 = fmax (x1, b[2] + m);
        y1 = fmax (y1, b[3] + m);
    }
    GEOSGeometry *qbox = GEOSGeom_createRectangle_r (self->ctx, x0 - m, y0 - m, x1 + m, y1 + m);
    if (!qbox)
        return -1;
    self->n_q = 0;
    self->q_oom = 0;
    GEOSSTRtree_query_r (self->ctx, self->ctree, qbox, s_q_push, self);
    GEOSGeom_destroy_r (self->ctx, qbox);
    if (self->q_oom) {
        snprintf (self->gmsg, sizeof self->gmsg, "out of memory");
        return -1;
    }
    uint32_t nk = 0;
    for (uint32_t i = 0; i < self->n_q; i++)
        if (self->flag[self->q[i]] & F_STABLE)
            self->q[nk++] = self->q[i];
    qsort (self->q, nk, sizeof *self->q, s_u32_cmp);

    GEOSGeometry *fresh = NULL;
    if (*cache && 2 * (uint64_t) nk < self->n_stable) {
        int lok = 1;
        GEOSGeometry *box = GEOSGeom_createRectangle_r (self->ctx, x0, y0, x1, y1);
        GEOSGeometry *outside = box ? GEOSDifference_r (self->ctx, *cache, box) : NULL;
        GEOSGeometry *inside = NULL;
        lok = outside != NULL;
        if (lok && nk > 0) {
            GEOSGeometry *u = s_union_rmax (self, self->q, nk, rmax, &lok);
            if (u) {
                inside = GEOSIntersection_r (self->ctx, u, box);
                GEOSGeom_destroy_r (self->ctx, u);
            }
            lok = inside != NULL;
        }
        if (lok)
            fresh = s_union2 (self, outside, inside, &lok);
        else if (outside)
            GEOSGeom_destroy_r (self->ctx, outside);
        if (box)
            GEOSGeom_destroy_r (self->ctx, box);
        /* The clip can leave a line or point where a buffer touches the box
         * edge; anything but a polygonal result, or a failed overlay (a
         * robustness corner of the clip), falls back to the full rebuild. */
        if (fresh) {
            int type = GEOSGeomTypeId_r (self->ctx, fresh);
            if (type != GEOS_POLYGON && type != GEOS_MULTIPOLYGON) {
                GEOSGeom_destroy_r (self->ctx, fresh);
                fresh = NULL;
            } else
                self->st.cache_local++;
        }
    }
    if (!fresh) {
        uint32_t ns = 0;
        for (uint32_t i = 0; i < self->n_set; i++)
            if (self->flag[self->set[i]] & F_STABLE)
                self->set2[ns++] = self->set[i];
        fresh = s_union_rmax (self, self->set2, ns, rmax, &ok);
        if (!ok)
            return -1;
        self->st.cache_full++;
    }
    if (*cache)
        GEOSGeom_destroy_r (self->ctx, *cache);
    *cache = fresh;
    return 0;
}

static void s_cand_push (void *item, void *arg)
{
    flood_t *self = arg;
    uint32_t i = (uint32_t) ((uintptr_t) item - 1);
    if (self->stamp[i] == self->stamp_now)
        return;
    self->stamp[i] = self->stamp_now;
    if (VEC_RESERVE (self->cand, self->cand_cap, (size_t) self->n_cand + 1) != 0) {
        self->cand_oom = 1;
        return;
    }
    self->cand[self->n_cand++] = i;
}

/* Customers inside or on the boundary of poly: a house on the edge of the
 * water counts as flooded. Marks them in the episode's flooded list. */
static int s_count_customers (flood_t *self, const GEOSGeometry *poly, uint64_t *out,
                            char *err, size_t err_len)
{
    *out = 0;
    if (self->ncust == 0)
        return 0;
    if (++self->stamp_now == 0) {
        memset (self->stamp, 0, (size_t) self->ncust * sizeof *self->stamp);
        self->stamp_now = 1;
    }
    self->n_cand = 0;
    self->cand_oom = 0;
    int parts = GEOSGetNumGeometries_r (self->ctx, poly);
    if (parts < 0)
        return s_gfail (self, err, err_len, "GEOSGetNumGeometries");
    for (int i = 0; i < parts; i++)
        GEOSSTRtree_query_r (self->ctx, self->utree, GEOSGetGeometryN_r (self->ctx, poly, i),
                             s_cand_push, self);
    if (self->cand_oom)
        return err_fail (err, err_len, "flood: out of memory for the candidate customers");
    const GEOSPreparedGeometry *prep = GEOSPrepare_r (self->ctx, poly);
    if (!prep)
        return s_gfail (self, err, err_len, "GEOSPrepare");
    const area_t *a = self->area;
    uint64_t sum = 0;
    for (uint32_t j = 0; j < self->n_cand; j++) {
        uint32_t i = self->cand[j];
        GEOSGeometry *pt = GEOSGeom_createPointFromXY_r (self->ctx, a->cust_x[i], a->cust_y[i]);
        char in = pt ? GEOSPreparedIntersects_r (self->ctx, prep, pt) : 2;
        if (pt)
            GEOSGeom_destroy_r (self->ctx, pt);
        self->st.point_tests++;
        if (in == 2) {
            GEOSPreparedGeom_destroy_r (self->ctx, prep);
            return s_gfail (self, err, err_len, "prepared point-in-polygon test");
        }
        if (in) {
            sum += a->cust_count[i];
            if (!self->cflag[i]) {
                self->cflag[i] = 1;
                self->fl[self->n_fl++] = i;
            }
        }
    }
    GEOSPreparedGeom_destroy_r (self->ctx, prep);
    *out = sum;
    return 0;
}

static int s_check_outages (const flood_t *self, const interval_t *const *outages,
                          const uint32_t *n_outages, char *err, size_t err_len)
{
    if (self->np > 0 && (!outages || !n_outages))
        return err_fail (err, err_len, "flood: no pump outage arrays given for %u pumps", self->np);
    for (uint32_t p = 0; p < self->np; p++) {
        const interval_t *iv = outages[p];
        if (n_outages[p] > 0 && !iv)
            return err_fail (err, err_len,
                             "flood: pump %u has %u outages but no array", p, n_outages[p]);
        for (uint32_t i = 0; i < n_outages[p]; i++)
            if (!isfinite (iv[i].start) || !isfinite (iv[i].end) || !(iv[i].start >= 0.0)
                || !(iv[i].end > iv[i].start) || (i > 0 && iv[i].start < iv[i - 1].end)) {
                return err_fail (err, err_len, "flood: pump %u outage %u [%g, %g) is not a sorted, "
                                 "disjoint, non-empty interval from hour 0 on",
                                 p, i, iv[i].start, iv[i].end);
            }
    }
    return 0;
}

/* Writes the peak polygon as MultiPolygon WKB into out. */
static int s_write_wkb (flood_t *self, const GEOSGeometry *peak, flood_result_t *out,
                      char *err, size_t err_len)
{
    GEOSGeometry *multi = NULL;
    const GEOSGeometry *g = peak;
    int type = GEOSGeomTypeId_r (self->ctx, peak);
    if (type == GEOS_POLYGON) {
        GEOSGeometry *clone = GEOSGeom_clone_r (self->ctx, peak);
        multi = clone ? GEOSGeom_createCollection_r (self->ctx, GEOS_MULTIPOLYGON, &clone, 1) : NULL;
        if (!multi)
            return s_gfail (self, err, err_len, "MultiPolygon of the peak polygon");
        g = multi;
    } else if (type != GEOS_MULTIPOLYGON) {
        return err_fail (err, err_len,
                         "flood: the peak flood polygon has GEOS type %d, not a polygon", type);
    }
    size_t len = 0;
    unsigned char *buf = GEOSWKBWriter_write_r (self->ctx, self->wkb, g, &len);
    if (multi)
        GEOSGeom_destroy_r (self->ctx, multi);
    if (!buf)
        return s_gfail (self, err, err_len, "WKB writer");
    if (VEC_RESERVE (out->peak_wkb, out->peak_wkb_cap, len) != 0) {
        GEOSFree_r (self->ctx, buf);
        return err_fail (err, err_len, "flood: out of memory for %zu bytes of WKB", len);
    }
    memcpy (out->peak_wkb, buf, len);
    out->peak_wkb_len = len;
    GEOSFree_r (self->ctx, buf);
    return 0;
}

static void s_zero_result (flood_result_t *out)
{
    out->cust_peak = out->persistence_h = out->cust_auc = 0.0;
    out->area_peak_m2 = out->area_auc_m2h = 0.0;
    out->peak_hour = 0;
    out->peak_wkb_len = 0;
    out->n_flooded = 0;
}

/* One episode's polygons and running sums, shared by flood_run's phases.
 * cur is the polygon of the latest hour, peak the one of largest area
 * (they may be the same geometry), cache the union of the stable
 * conduits' buffers. */
typedef struct {
    GEOSGeometry *cache, *cur, *peak;
    uint64_t cust, cust_peak, cust_auc;
    double area;
} episode_t;

/* The first hour mark at which some front is active (INFINITY when none
 * is: the fast path) and the end of the last outage. */
static void s_first_mark (const flood_t *self, const config_t *cfg,
                          const interval_t *const *outages, const uint32_t *n_outages,
                          double *t_first, double *t_end)
{
    *t_end = 0.0;
    *t_first = INFINITY;
    for (uint32_t p = 0; p < self->np; p++)
        for (uint32_t i = 0; i < n_outages[p]; i++) {
            const interval_t *iv = &outages[p][i];
            *t_end = fmax (*t_end, iv->end);
            double t0 = ceil (iv->start + cfg->flood_delay_h);
            if (t0 < iv->end)
                *t_first = fmin (*t_first, t0);
        }
}

/* The buffers of the flooded conduits that are not stable, into gv.
 * Returns how many, or -1 with gmsg set and none left over. */
static int64_t s_moving_buffers (flood_t *self)
{
    uint32_t ng = 0;
    for (uint32_t i = 0; i < self->n_set; i++) {
        uint32_t c = self->set[i];
        if (!(self->radius[c] > 0.0) || (self->flag[c] & F_STABLE))
            continue;
        bool fail = false;
        if (VEC_RESERVE (self->gv, self->gv_cap, (size_t) ng + 1) != 0) {
            snprintf (self->gmsg, sizeof self->gmsg, "out of memory");
            fail = true;
        } else if (!(self->gv[ng] = s_buffer_of (self, c, self->radius[c])))
            fail = true;
        if (fail) {
            for (uint32_t k = 0; k < ng; k++)
                GEOSGeom_destroy_r (self->ctx, self->gv[k]);
            return -1;
        }
        ng++;
    }
    return ng;
}

/* Steps 3 and 4 for an hour in which some radius changed: the stable
 * cache brought up to date, the new polygon (cache plus moving buffers) in
 * ep->cur, and its area and customers. */
static int s_hour_polygon (flood_t *self, const config_t *cfg, episode_t *ep,
                           char *err, size_t err_len)
{
    int ok = 1;
    if (self->n_leave > 0 && s_rebuild_cache (self, &ep->cache, cfg->r_max_m) != 0)
        return s_gfail (self, err, err_len, "stable-cache rebuild");
    if (self->n_add > 0) {
        ep->cache = s_union2 (self, ep->cache,
                              s_union_rmax (self, self->add, self->n_add, cfg->r_max_m, &ok),
                              &ok);
        if (!ok)
            return s_gfail (self, err, err_len, "stable-cache union");
        self->n_stable += self->n_add;
    }
    int64_t ng = s_moving_buffers (self);
    if (ng < 0)
        return s_gfail (self, err, err_len, "conduit buffer");
    GEOSGeometry *moving = s_union_gv (self, (uint32_t) ng, &ok);
    GEOSGeometry *base = NULL;
    if (ok && ep->cache && !(base = GEOSGeom_clone_r (self->ctx, ep->cache)))
        ok = 0;
    GEOSGeometry *poly = ok ? s_union2 (self, base, moving, &ok) : NULL;
    if (!ok) {
        if (moving && !base)
            GEOSGeom_destroy_r (self->ctx, moving);
        return s_gfail (self, err, err_len, "hourly union");
    }
    if (ep->cur && ep->cur != ep->peak)
        GEOSGeom_destroy_r (self->ctx, ep->cur);
    ep->cur = poly;
    ep->area = 0.0;
    ep->cust = 0;
    if (!ep->cur)
        return 0;
    if (GEOSArea_r (self->ctx, ep->cur, &ep->area) != 1)
        return s_gfail (self, err, err_len, "GEOSArea");
    return s_count_customers (self, ep->cur, &ep->cust, err, err_len);
}

/* Adds hour t's polygon to the episode's sums and keeps it when it is the
 * largest so far. */
static void s_record_hour (flood_t *self, episode_t *ep, double t, flood_result_t *out)
{
    if (!ep->cur || !(ep->area > 0.0))
        return;
    out->persistence_h += 1.0;
    ep->cust_auc += ep->cust;
    out->area_auc_m2h += ep->area;
    if (ep->cust > ep->cust_peak)
        ep->cust_peak = ep->cust;
    if (ep->area > out->area_peak_m2) {
        out->area_peak_m2 = ep->area;
        out->peak_hour = (uint32_t) t;
        if (ep->peak && ep->peak != ep->cur)
            GEOSGeom_destroy_r (self->ctx, ep->peak);
        ep->peak = ep->cur;
    }
}

/* The episode's results: the customer sums, the peak polygon's WKB and
 * the sorted list of customers flooded at some hour. */
static int s_finish (flood_t *self, const episode_t *ep, flood_result_t *out,
                     char *err, size_t err_len)
{
    out->cust_peak = (double) ep->cust_peak;
    out->cust_auc = (double) ep->cust_auc;
    if (ep->peak && s_write_wkb (self, ep->peak, out, err, err_len) != 0)
        return -1;
    qsort (self->fl, self->n_fl, sizeof *self->fl, s_u32_cmp);
    if (VEC_RESERVE (out->flooded, out->flooded_cap, self->n_fl) != 0)
        return err_fail (err, err_len, "flood: out of memory for %u flooded customers",
                         self->n_fl);
    if (self->n_fl)
        memcpy (out->flooded, self->fl, (size_t) self->n_fl * sizeof *self->fl);
    out->n_flooded = self->n_fl;
    return 0;
}

int flood_run (flood_t *self, const config_t *cfg, const interval_t *const *outages,
               const uint32_t *n_outages, rng_t *rng, flood_result_t *out,
               char *err, size_t err_len)
{
    if (flood_check_config (cfg, err, err_len) != 0
        || s_check_outages (self, outages, n_outages, err, err_len) != 0)
        return -1;
    s_episode_reset (self);
    s_zero_result (out);
    self->gmsg[0] = '\0';
    double t_first, t_end;
    s_first_mark (self, cfg, outages, n_outages, &t_first, &t_end);
    if (!isfinite (t_first)) {
        self->st.runs++;
        self->st.fast_runs++;
        return 0;
    }
    /* Every conduit leaves the set at most ceil(r_max / shrink_min) hours
     * after the last outage ends; more hours would be a bug, not a flood. */
    const double t_limit = ceil (t_end) + ceil (cfg->r_max_m / cfg->shrink_min_m) + 2.0;
    episode_t ep = {0};
    int rc = -1;
    for (double t = t_first;; t += 1.0) {
        if (t > t_limit) {
            err_set (err, err_len, "flood: the flood did not recede by hour %g", t_limit);
            goto done;
        }
        for (uint32_t p = 0; p < self->np; p++)
            s_step_pump (self, p, t, outages[p], n_outages[p], cfg, rng);
        bool changed = s_step_conduits (self, cfg, rng);
        self->st.hours++;
        if (!changed)
            self->st.hours_reused++;
        else if (s_hour_polygon (self, cfg, &ep, err, err_len) != 0)
            goto done;
        s_record_hour (self, &ep, t, out);
        if (self->obs)
            self->obs (self->obs_arg, (uint32_t) t, self->reach, self->np, self->radius, self->nc,
                       ep.cur ? ep.cust : 0, ep.cur ? ep.area : 0.0);
        if (t + 1.0 >= t_end && self->n_set == 0)
            break;
    }
    if (s_finish (self, &ep, out, err, err_len) != 0)
        goto done;
    self->st.runs++;
    rc = 0;
done:
    if (ep.cur && ep.cur != ep.peak)
        GEOSGeom_destroy_r (self->ctx, ep.cur);
    if (ep.peak)
        GEOSGeom_destroy_r (self->ctx, ep.peak);
    if (ep.cache)
        GEOSGeom_destroy_r (self->ctx, ep.cache);
    if (rc != 0) {
        s_episode_reset (self);
        s_zero_result (out);
    }
    return rc;
}
