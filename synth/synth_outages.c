/*
 * synth_outages.c - hourly outage-polygon snapshots of a bundled event's
 * truth episode (see synth_outages.h).
 *
 * The per-area work is done once in synth_outages_new: the power tree in
 * preorder, so that the customers downstream of any component are one
 * contiguous slice of cust_order (a node's subtree is the preorder range
 * [pre[v], pre_end[v])). Per event, each hour's topmost outages come from
 * one sort of the active components by preorder and a sweep (subtree ranges
 * are nested or disjoint), and each component's polygon is built with GEOS
 * the first hour it is topmost and kept as GeoJSON text for the other hours.
 */
#include "synth_outages.h"

#include "sbuf.h"

#include "errmsg.h"
#include "truth.h"
#include "utc.h"

#include <errno.h>
#include <geos_c.h>
#include <math.h>
#include <proj.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Quarter-circle segments of the buffer: 4 keeps a polygon at about 30
 * vertices, and the chords still stay >= 98 % of buffer_m away from the
 * hull, so no customer on the hull lands near the boundary. */
#define BUFFER_QUADSEGS 4

struct synth_outages_t {
    const area_t *area;
    double buffer_m;
    uint32_t *pre, *pre_end;  /* per node: preorder position, one past its subtree */
    uint32_t *cust_off;       /* n_nodes + 1: customers at preorder positions < p */
    uint32_t *cust_order;     /* customer ids by preorder of their node */
    uint64_t *cust_cum;       /* n_customers + 1 prefix sums of counts in that order */
    GEOSContextHandle_t geos;
    char geos_msg[512];
    PJ_CONTEXT *pctx;
    PJ *pj;                   /* EPSG:srid -> EPSG:4326, x/y in, lon/lat out */
};

/* ---- construction ------------------------------------------------------ */

static void s_geos_message (const char *fmt, ...)
{
    (void) fmt;
}

static void s_geos_error (const char *message, void *userdata)
{
    synth_outages_t *self = userdata;
    snprintf (self->geos_msg, sizeof self->geos_msg, "%s", message);
}

void synth_outages_destroy (synth_outages_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    synth_outages_t *self = *self_p;
    free (self->pre);
    free (self->pre_end);
    free (self->cust_off);
    free (self->cust_order);
    free (self->cust_cum);
    if (self->geos)
        GEOS_finish_r (self->geos);
    if (self->pj)
        proj_destroy (self->pj);
    if (self->pctx)
        proj_context_destroy (self->pctx);
    free (self);
    *self_p = NULL;
}

/* Preorder of the power tree from every feeder root, in feeder order, with
 * children in edge order: a pure function of the area. */
static int s_build_preorder (synth_outages_t *self, char *err, size_t err_len)
{
    const area_t *a = self->area;
    uint32_t nn = a->n_nodes;
    int rc = -1;
    uint32_t *child_off = calloc ((size_t) nn + 1, sizeof *child_off);
    uint32_t *child = malloc ((a->n_edges ? a->n_edges : 1) * sizeof *child);
    uint32_t *stack = malloc ((nn ? nn : 1) * sizeof *stack);
    uint32_t *order = malloc ((nn ? nn : 1) * sizeof *order);
    uint32_t *parent = malloc ((nn ? nn : 1) * sizeof *parent);
    uint32_t *fill = calloc ((size_t) nn + 1, sizeof *fill);
    if (!child_off || !child || !stack || !order || !parent || !fill) {
        err_set (err, err_len, "synth outages: out of memory for %u nodes", nn);
        goto done;
    }
    for (uint32_t v = 0; v < nn; v++)
        parent[v] = UINT32_MAX;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        child_off[a->edge_from[e] + 1]++;
        parent[a->edge_to[e]] = a->edge_from[e];
    }
    for (uint32_t v = 0; v < nn; v++)
        child_off[v + 1] += child_off[v];
    for (uint32_t e = 0; e < a->n_edges; e++) {
        uint32_t u = a->edge_from[e];
        child[child_off[u] + fill[u]++] = a->edge_to[e];
    }
    uint32_t pos = 0;
    for (uint32_t f = 0; f < a->n_feeders; f++) {
        uint32_t sp = 0;
        stack[sp++] = a->feeder_root[f];
        while (sp > 0) {
            uint32_t v = stack[--sp];
            if (pos >= nn) {
                err_set (err, err_len, "synth outages: the power graph is not a forest");
                goto done;
            }
            self->pre[v] = pos;
            order[pos++] = v;
            /* Pushed in reverse so the first child is visited first. */
            for (uint32_t k = child_off[v + 1]; k > child_off[v]; k--)
                stack[sp++] = child[k - 1];
        }
    }
    if (pos != nn) {
        err_set (err, err_len, "synth outages: %u of %u nodes are not below a feeder root",
                 nn - pos, nn);
        goto done;
    }
    /* Subtree sizes, children before parents (reverse preorder). */
    for (uint32_t v = 0; v < nn; v++)
        self->pre_end[v] = 1;
    for (uint32_t p = nn; p > 0; p--) {
        uint32_t v = order[p - 1];
        if (parent[v] != UINT32_MAX)
            self->pre_end[parent[v]] += self->pre_end[v];
    }
    for (uint32_t v = 0; v < nn; v++)
        self->pre_end[v] += self->pre[v];
    rc = 0;
done:
    free (child_off);
    free (child);
    free (stack);
    free (order);
    free (parent);
    free (fill);
    return rc;
}

synth_outages_t *synth_outages_new (const area_t *area, double buffer_m,
                                    char *err, size_t err_len)
{
    if (area_validate (area, err, err_len) != 0)
        return NULL;
    if (!(buffer_m > 0.0) || !isfinite (buffer_m)) {
        err_set (err, err_len, "synth outages: the polygon buffer must be a positive number "
                 "of metres, got %g", buffer_m);
        return NULL;
    }
    synth_outages_t *self = calloc (1, sizeof *self);
    if (!self) {
        err_set (err, err_len, "synth outages: out of memory");
        return NULL;
    }
    self->area = area;
    self->buffer_m = buffer_m;
    size_t nn = area->n_nodes ? area->n_nodes : 1, nc = area->n_customers;
    self->pre = malloc (nn * sizeof *self->pre);
    self->pre_end = malloc (nn * sizeof *self->pre_end);
    self->cust_off = calloc (nn + 1, sizeof *self->cust_off);
    self->cust_order = malloc ((nc ? nc : 1) * sizeof *self->cust_order);
    self->cust_cum = malloc ((nc + 1) * sizeof *self->cust_cum);
    if (!self->pre || !self->pre_end || !self->cust_off || !self->cust_order
        || !self->cust_cum) {
        err_set (err, err_len, "synth outages: out of memory for %u nodes and %u customers",
                 area->n_nodes, area->n_customers);
        goto fail;
    }
    if (s_build_preorder (self, err, err_len) != 0)
        goto fail;
    /* Counting sort of the customers by their node's preorder position;
     * within a node, by customer id. */
    for (uint32_t c = 0; c < nc; c++)
        self->cust_off[self->pre[area->cust_node[c]] + 1]++;
    for (uint32_t p = 0; p < area->n_nodes; p++)
        self->cust_off[p + 1] += self->cust_off[p];
    for (uint32_t c = 0; c < nc; c++) {
        uint32_t p = self->pre[area->cust_node[c]];
        /* cust_off[p] is used as the fill cursor, then restored below. */
        self->cust_order[self->cust_off[p]++] = c;
    }
    for (uint32_t p = area->n_nodes; p > 0; p--)
        self->cust_off[p] = self->cust_off[p - 1];
    self->cust_off[0] = 0;
    self->cust_cum[0] = 0;
    for (uint32_t k = 0; k < nc; k++)
        self->cust_cum[k + 1] = self->cust_cum[k] + area->cust_count[self->cust_order[k]];

    self->geos = GEOS_init_r ();
    if (!self->geos) {
        err_set (err, err_len, "synth outages: GEOS_init_r failed");
        goto fail;
    }
    GEOSContext_setNoticeHandler_r (self->geos, s_geos_message);
    GEOSContext_setErrorMessageHandler_r (self->geos, s_geos_error, self);

    self->pctx = proj_context_create ();
    if (!self->pctx) {
        err_set (err, err_len, "synth outages: cannot create a PROJ context");
        goto fail;
    }
    proj_log_level (self->pctx, PJ_LOG_NONE);
    char source[32];
    snprintf (source, sizeof source, "EPSG:%d", (int) area->srid);
    PJ *raw = proj_create_crs_to_crs (self->pctx, source, "EPSG:4326", NULL);
    if (raw) {
        /* Longitude first, as RFC 7946 orders positions. */
        self->pj = proj_normalize_for_visualization (self->pctx, raw);
        proj_destroy (raw);
    }
    if (!self->pj) {
        err_set (err, err_len, "synth outages: PROJ has no transformation from %s to "
                 "EPSG:4326: %s", source,
                 proj_context_errno_string (self->pctx, proj_context_errno (self->pctx)));
        goto fail;
    }
    return self;
fail:
    synth_outages_destroy (&self);
    return NULL;
}

/* ---- one component's polygon ------------------------------------------ */

/* Appends the GeoJSON Polygon of the buffered hull of customers
 * cust_order[lo..hi) to b, in lon/lat with a counter-clockwise ring.
 * 0 / -1 with a message. */
static int s_polygon_json (synth_outages_t *self, uint32_t lo, uint32_t hi, sbuf_t *b,
                         char *err, size_t err_len)
{
    const area_t *a = self->area;
    GEOSContextHandle_t g = self->geos;
    uint32_t k = hi - lo;
    int rc = -1;
    GEOSGeometry **pts = calloc (k, sizeof *pts);
    GEOSGeometry *mp = NULL, *hull = NULL, *buf = NULL;
    double *lon = NULL, *lat = NULL;
    if (!pts)
        return err_fail (err, err_len, "out of memory for %u points", k);
    self->geos_msg[0] = '\0';
    for (uint32_t i = 0; i < k; i++) {
        uint32_t c = self->cust_order[lo + i];
        pts[i] = GEOSGeom_createPointFromXY_r (g, a->cust_x[c], a->cust_y[c]);
        if (!pts[i]) {
            for (uint32_t j = 0; j < i; j++)
                GEOSGeom_destroy_r (g, pts[j]);
            err_set (err, err_len, "GEOS point: %s", self->geos_msg);
            free (pts);
            return -1;
        }
    }
    /* The collection takes ownership of the points. */
    mp = GEOSGeom_createCollection_r (g, GEOS_MULTIPOINT, pts, k);
    if (!mp) {
        for (uint32_t j = 0; j < k; j++)
            GEOSGeom_destroy_r (g, pts[j]);
        err_set (err, err_len, "GEOS multipoint: %s", self->geos_msg);
        goto done;
    }
    hull = GEOSConvexHull_r (g, mp);
    if (!hull) {
        err_set (err, err_len, "GEOS convex hull: %s", self->geos_msg);
        goto done;
    }
    buf = GEOSBuffer_r (g, hull, self->buffer_m, BUFFER_QUADSEGS);
    if (!buf || GEOSGeomTypeId_r (g, buf) != GEOS_POLYGON) {
        err_set (err, err_len, "GEOS buffer: %s",
                 self->geos_msg[0] ? self->geos_msg : "the result is not one polygon");
        goto done;
    }
    const GEOSGeometry *ring = GEOSGetExteriorRing_r (g, buf);
    const GEOSCoordSequence *seq = ring ? GEOSGeom_getCoordSeq_r (g, ring) : NULL;
    unsigned int n = 0;
    if (!seq || !GEOSCoordSeq_getSize_r (g, seq, &n) || n < 4) {
        err_set (err, err_len, "GEOS buffer: no exterior ring");
        goto done;
    }
    lon = malloc (n * sizeof *lon);
    lat = malloc (n * sizeof *lat);
    if (!lon || !lat) {
        err_set (err, err_len, "out of memory for a ring of %u points", n);
        goto done;
    }
    double area2 = 0.0;
    for (unsigned int i = 0; i < n; i++) {
        double x, y;
        if (!GEOSCoordSeq_getXY_r (g, seq, i, &x, &y)) {
            err_set (err, err_len, "GEOS ring: cannot read point %u", i);
            goto done;
        }
        PJ_COORD c = proj_trans (self->pj, PJ_FWD, proj_coord (x, y, 0, 0));
        if (!isfinite (c.xy.x) || !isfinite (c.xy.y) || c.xy.x == HUGE_VAL) {
            err_set (err, err_len, "PROJ: (%.1f, %.1f) in EPSG:%d has no longitude/latitude",
                     x, y, (int) a->srid);
            goto done;
        }
        lon[i] = c.xy.x;
        lat[i] = c.xy.y;
        if (i > 0)
            area2 += lon[i - 1] * lat[i] - lon[i] * lat[i - 1];
    }
    /* RFC 7946 wants exterior rings counter-clockwise (positive area);
     * GEOS builds buffers clockwise. */
    bool reverse = area2 < 0.0;
    sbuf_printf (b, "{\"type\":\"Polygon\",\"coordinates\":[[");
    for (unsigned int i = 0; i < n; i++) {
        unsigned int j = reverse ? n - 1 - i : i;
        sbuf_printf (b, "%s[%.7f,%.7f]", i ? "," : "", lon[j], lat[j]);
    }
    sbuf_printf (b, "]]}");
    rc = 0;
done:
    if (buf)
        GEOSGeom_destroy_r (g, buf);
    if (hull)
        GEOSGeom_destroy_r (g, hull);
    if (mp)
        GEOSGeom_destroy_r (g, mp);
    free (pts);
    free (lon);
    free (lat);
    return rc;
}

/* ---- one event ---------------------------------------------------------- */

static int s_cmp_u64 (const void *x, const void *y)
{
    uint64_t a = *(const uint64_t *) x, b = *(const uint64_t *) y;
    return (a > b) - (a < b);
}

static int s_write_file (const char *path, const sbuf_t *b, char *err, size_t err_len)
{
    FILE *f = fopen (path, "wb");
    if (!f)
        return err_fail (err, err_len, "%s: %s", path, strerror (errno));
    size_t w = fwrite (b->data, 1, b->len, f);
    int bad = w != b->len || ferror (f);
    if (fclose (f) != 0 || bad)
        return err_fail (err, err_len, "%s: write failed: %s", path, strerror (errno));
    return 0;
}

/* One event's files in progress: its truth episode, each failure's
 * downstream node, the components active at the current hour, the
 * polygons built so far as GeoJSON text (component i's is poly_len[i]
 * bytes at poly_at[i] in poly, poly_at[i] = SIZE_MAX until built), the
 * current hour's file and the report. */
typedef struct {
    const event_t *ev;
    truth_outage_t tr;
    uint32_t *node;
    uint64_t *active;
    size_t *poly_at, *poly_len;
    sbuf_t file, poly;
    synth_outages_report_t rep;
} event_files_t;

static void s_event_files_free (event_files_t *w)
{
    truth_outage_free (&w->tr);
    sbuf_free (&w->file);
    sbuf_free (&w->poly);
    free (w->node);
    free (w->active);
    free (w->poly_at);
    free (w->poly_len);
}

/* The event's truth episode and the per-failure arrays. */
static int s_event_files_init (const synth_outages_t *self, const event_t *ev, event_files_t *w,
                               char *err, size_t err_len)
{
    const area_t *a = self->area;
    char terr[512];
    w->ev = ev;
    if (truth_outage (a, ev, &w->tr, terr, sizeof terr) != 0)
        return err_fail (err, err_len, "synth outages: %s: %s", ev ? ev->name : "(null)", terr);
    uint32_t nf = w->tr.n_failed;
    size_t cap = nf ? nf : 1;
    w->node = malloc (cap * sizeof *w->node);
    w->active = malloc (cap * sizeof *w->active);
    w->poly_at = malloc (cap * sizeof *w->poly_at);
    w->poly_len = calloc (cap, sizeof *w->poly_len);
    if (!w->node || !w->active || !w->poly_at || !w->poly_len)
        return err_fail (err, err_len, "synth outages: %s: out of memory for %u failures",
                         ev->name, nf);
    for (uint32_t i = 0; i < nf; i++) {
        w->node[i] = a->edge_to[w->tr.edge[i]];
        w->poly_at[i] = SIZE_MAX; /* not built yet */
    }
    w->rep.n_failed = nf;
    return 0;
}

/* The components failed and unrepaired at mark h, with the engine's rule
 * (out during [fail_t, rest_t)), into active by the preorder position of
 * their downstream node (unique per component: a node has one incoming
 * edge). Returns how many. */
static uint32_t s_active_at (const synth_outages_t *self, event_files_t *w, uint32_t h)
{
    uint32_t na = 0;
    for (uint32_t i = 0; i < w->tr.n_failed; i++)
        if (w->tr.fail_t[i] <= (double) h && (double) h < w->tr.rest_t[i])
            w->active[na++] = ((uint64_t) self->pre[w->node[i]] << 32) | i;
    qsort (w->active, na, sizeof *w->active, s_cmp_u64);
    return na;
}

/* Hour h's FeatureCollection (timestamp t) into w->file: one feature per
 * topmost outage with customers downstream, its polygon built the first
 * time it is needed. *out gets the customers dropped, *n_feat the count. */
static int s_hour_json (synth_outages_t *self, event_files_t *w, uint32_t h, int64_t t,
                        uint64_t *out, uint32_t *n_feat, char *err, size_t err_len)
{
    const area_t *a = self->area;
    const event_t *ev = w->ev;
    uint32_t na = s_active_at (self, w, h);
    char ts[32];
    utc_format (t, UTC_ISO_SECONDS, ts, sizeof ts);
    w->file.len = 0;
    sbuf_printf (&w->file, "{\"type\":\"FeatureCollection\",\"timestamp\":\"%s\","
                 "\"event\":\"%s\",\"area\":\"%s\",\"hour\":%u,\"features\":[",
                 ts, ev->name, a->name, h);
    uint32_t cur_end = 0;
    *out = 0;
    *n_feat = 0;
    for (uint32_t k = 0; k < na; k++) {
        uint32_t i = (uint32_t) (w->active[k] & 0xffffffffu), v = w->node[i];
        if (self->pre[v] < cur_end)
            continue; /* below a topmost outage: already dark */
        cur_end = self->pre_end[v];
        uint32_t lo = self->cust_off[self->pre[v]], hi = self->cust_off[self->pre_end[v]];
        if (lo == hi)
            continue; /* nobody downstream: nothing to draw */
        uint64_t dropped = self->cust_cum[hi] - self->cust_cum[lo];
        *out += dropped;
        if (w->poly_at[i] == SIZE_MAX) {
            size_t at = w->poly.len;
            char perr[256];
            if (s_polygon_json (self, lo, hi, &w->poly, perr, sizeof perr) != 0)
                return err_fail (err, err_len, "synth outages: %s: component %u: %s", ev->name,
                                 w->tr.edge[i], perr);
            w->poly_at[i] = at;
            w->poly_len[i] = w->poly.len - at;
            w->rep.n_polygons++;
        }
        uint32_t e = w->tr.edge[i];
        char since[32];
        utc_format (ev->start_unix + (int64_t) (3600.0 * w->tr.fail_t[i]), UTC_ISO_SECONDS,
                    since, sizeof since);
        sbuf_printf (&w->file, "%s{\"type\":\"Feature\",\"properties\":{\"component\":%u,"
                     "\"kind\":\"%s\",\"feeder\":%u,\"customers\":%llu,\"out_since\":\"%s\"},"
                     "\"geometry\":%.*s}",
                     *n_feat ? "," : "", e, comp_kind_name (a->edge_kind[e]),
                     a->edge_feeder[e], (unsigned long long) dropped, since,
                     (int) w->poly_len[i], w->poly.data + w->poly_at[i]);
        (*n_feat)++;
    }
    sbuf_printf (&w->file, "]}\n");
    if (w->file.failed || w->poly.failed)
        return err_fail (err, err_len, "synth outages: %s: out of memory for hour %u",
                         ev->name, h);
    return 0;
}

/* Writes the hour's file as DIR/EVENT_YYYYMMDDTHHMMZ.geojson. */
static int s_hour_file (const char *dir, const event_files_t *w, int64_t t,
                        char *err, size_t err_len)
{
    char stamp[32], path[4096], terr[512];
    utc_format (t, UTC_COMPACT_MIN, stamp, sizeof stamp);
    int pn = snprintf (path, sizeof path, "%s/%s_%s.geojson", dir, w->ev->name, stamp);
    if (pn < 0 || (size_t) pn >= sizeof path)
        return err_fail (err, err_len, "synth outages: %s: the folder name is too long",
                         w->ev->name);
    if (s_write_file (path, &w->file, terr, sizeof terr) != 0)
        return err_fail (err, err_len, "synth outages: %s: %s", w->ev->name, terr);
    return 0;
}

int synth_outages_write_event (synth_outages_t *self, const event_t *ev, const char *dir,
                               synth_outages_report_t *report, char *err, size_t err_len)
{
    event_files_t w = {0};
    int rc = -1;
    if (s_event_files_init (self, ev, &w, err, err_len) != 0)
        goto done;
    for (uint32_t h = 0; h < w.tr.n_traj; h++) {
        int64_t t = ev->start_unix + 3600 * (int64_t) h;
        uint64_t out;
        uint32_t n_feat;
        if (s_hour_json (self, &w, h, t, &out, &n_feat, err, err_len) != 0)
            goto done;
        /* The polygons' customers are exactly the engine's count: the check
         * that the hours and the outage rule above are the engine's own. */
        if (out != w.tr.traj[h]) {
            err_set (err, err_len, "synth outages: %s: hour %u: the outages drop %llu customers "
                     "but the truth trajectory has %u", ev->name, h,
                     (unsigned long long) out, w.tr.traj[h]);
            goto done;
        }
        if (s_hour_file (dir, &w, t, err, err_len) != 0)
            goto done;
        if (h == 0)
            w.rep.first_unix = t;
        w.rep.last_unix = t;
        w.rep.n_files++;
        w.rep.n_features += n_feat;
        w.rep.customer_hours += out;
        if (out > w.rep.peak_out) {
            w.rep.peak_out = out;
            w.rep.peak_hour = h;
        }
    }
    if (report)
        *report = w.rep;
    rc = 0;
done:
    s_event_files_free (&w);
    return rc;
}
