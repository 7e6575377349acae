/*
 * test_swmm.c - the SWMM .inp importer (common/swmm.c).
 *
 *   - the models under $RESIL_DATA_DIR/swmm (pump-control, and the
 *     hand-written handmade/Lift_Stations.inp in US survey feet and GPM:
 *     vertices on conduits and on pumps, a duplex wet well, a storage node
 *     without a pump, links named like nodes) and the synthetic city's
 *     sewer written here as an .inp in US survey feet (12,000 conduits)
 *     import onto a grid power area covering them: counts equal those in
 *     the models' SOURCE notes (for the city: the generator's arrays) and
 *     an independent scan of the section lines done here; the area
 *     validates; every conduit's polyline starts and ends at its nodes'
 *     coordinates with the [VERTICES] rows in between, in file order;
 *     every length is its polyline's; every pump sits on its wet well and
 *     is fed from the bus a brute-force search finds nearest; two imports
 *     give identical arrays; the city imports in under 5 s;
 *   - nearest-bus mapping on a hand-built case (ties to the lowest bus
 *     index, the distance limit, unmapped pumps failing or dropped with
 *     their names) and on 300 random pumps against brute force;
 *   - the explicit pump table (bus index and x,y forms) and its errors;
 *   - bad files: truncated mid-line and at a line boundary, an unknown
 *     node, a malformed header, a non-numeric coordinate, garbage before
 *     the first section, an unknown section: each error names file:line
 *     (the line located here independently) and the area is unchanged.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "swmm.h"
#include "synth.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static char err[1024];
static char tmpdir[256];

/* ---- fixtures ----------------------------------------------------------- */

/* A file under $RESIL_DATA_DIR/swmm (tests/data/swmm; ctest sets it). */
static const char *data_path (const char *rel, char *buf, size_t len)
{
    const char *dir = getenv ("RESIL_DATA_DIR");
    if (!dir || !*dir)
        fail_msg ("RESIL_DATA_DIR is not set: run the test through ctest");
    snprintf (buf, len, "%s/swmm/%s", dir, rel);
    return buf;
}

static char *slurp (const char *path)
{
    FILE *f = fopen (path, "rb");
    if (!f)
        fail_msg ("cannot open %s", path);
    fseek (f, 0, SEEK_END);
    long n = ftell (f);
    fseek (f, 0, SEEK_SET);
    char *b = malloc ((size_t) n + 1);
    assert_non_null (b);
    assert_int_equal (fread (b, 1, (size_t) n, f), (size_t) n);
    b[n] = '\0';
    fclose (f);
    return b;
}

static void spit (const char *path, const char *text, size_t len)
{
    FILE *f = fopen (path, "wb");
    assert_non_null (f);
    assert_int_equal (fwrite (text, 1, len, f), len);
    fclose (f);
}

static const char *tmp_path (const char *name, char *buf, size_t len)
{
    snprintf (buf, len, "%s/%s", tmpdir, name);
    return buf;
}

/* A power area of buses on a square lattice covering [x0,x1] x [y0,y1],
 * chained in row order into one radial feeder, one patch over all. */
static area_t *grid_area (double x0, double y0, double x1, double y1, double step)
{
    uint32_t nx = (uint32_t) ceil ((x1 - x0) / step) + 1, ny = (uint32_t) ceil ((y1 - y0) / step) + 1;
    uint32_t n = nx * ny;
    area_t *a = area_new (n, n - 1, 1, 0, 1, 1);
    assert_non_null (a);
    snprintf (a->name, sizeof a->name, "test-grid");
    a->srid = 32617;
    for (uint32_t j = 0; j < ny; j++)
        for (uint32_t i = 0; i < nx; i++) {
            a->node_x[j * nx + i] = x0 + i * step;
            a->node_y[j * nx + i] = y0 + j * step;
        }
    for (uint32_t e = 0; e + 1 < n; e++) {
        a->edge_from[e] = e;
        a->edge_to[e] = e + 1;
        a->edge_kind[e] = KIND_PRIMARY;
        a->edge_overhead[e] = 1;
        a->edge_length[e] = step;
    }
    a->feeder_root[0] = 0;
    a->patch_box[0] = x0 - 1;
    a->patch_box[1] = y0 - 1;
    a->patch_box[2] = x1 + step + 1;
    a->patch_box[3] = y1 + step + 1;
    a->depot_x[0] = x0;
    a->depot_y[0] = y0;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    return a;
}

/* A power area with buses at the given points, chained. */
static area_t *point_area (const double *xy, uint32_t n)
{
    area_t *a = area_new (n, n - 1, 1, 0, 1, 0);
    assert_non_null (a);
    double lo = INFINITY, hi = -INFINITY;
    for (uint32_t i = 0; i < n; i++) {
        a->node_x[i] = xy[2 * i];
        a->node_y[i] = xy[2 * i + 1];
        lo = fmin (lo, fmin (xy[2 * i], xy[2 * i + 1]));
        hi = fmax (hi, fmax (xy[2 * i], xy[2 * i + 1]));
    }
    for (uint32_t e = 0; e + 1 < n; e++) {
        a->edge_from[e] = e;
        a->edge_to[e] = e + 1;
        a->edge_length[e] = 1.0;
    }
    a->patch_box[0] = lo - 1;
    a->patch_box[1] = lo - 1;
    a->patch_box[2] = hi + 1;
    a->patch_box[3] = hi + 1;
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    return a;
}

/* Nearest bus by brute force, ties to the lowest index; UINT32_MAX beyond r. */
static uint32_t brute_nearest (const area_t *a, double x, double y, double r)
{
    uint32_t best = UINT32_MAX;
    double bd = r * r;
    for (uint32_t i = 0; i < a->n_nodes; i++) {
        double dx = a->node_x[i] - x, dy = a->node_y[i] - y, d2 = dx * dx + dy * dy;
        if (d2 < bd || (d2 == bd && best == UINT32_MAX)) {
            bd = d2;
            best = i;
        }
    }
    return best;
}

/* ---- the independent scan of an .inp file ---------------------------------- */

typedef struct {
    char sec[32];
    char f[3][96];
    int nf;
    uint32_t line;
} row_t;

typedef struct {
    row_t *rows;
    size_t n;
} scan_t;

/* Every non-blank, non-comment row with its section and first three fields. */
static scan_t scan (const char *path)
{
    scan_t s = {NULL, 0};
    size_t cap = 0;
    FILE *f = fopen (path, "r");
    assert_non_null (f);
    char line[4096], sec[32] = "";
    for (uint32_t ln = 1; fgets (line, sizeof line, f); ln++) {
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '[') {
            sscanf (p + 1, "%31[^]]", sec);
            for (char *q = sec; *q; q++)
                if (*q >= 'a' && *q <= 'z')
                    *q -= 32;
            continue;
        }
        if (*p == ';' || *p == '\n' || *p == '\r' || !*p)
            continue;
        if (s.n == cap) {
            cap = cap ? 2 * cap : 1024;
            s.rows = realloc (s.rows, cap * sizeof *s.rows);
            assert_non_null (s.rows);
        }
        row_t *r = &s.rows[s.n++];
        memset (r, 0, sizeof *r);
        strcpy (r->sec, sec);
        r->line = ln;
        r->nf = sscanf (p, "%95s %95s %95s", r->f[0], r->f[1], r->f[2]);
    }
    fclose (f);
    return s;
}

static uint32_t scan_count (const scan_t *s, const char *sec)
{
    uint32_t n = 0;
    for (size_t i = 0; i < s->n; i++)
        n += strcmp (s->rows[i].sec, sec) == 0;
    return n;
}

/* ---- checks common to every whole model ---------------------------------- */

typedef struct {
    const row_t **by_name; /* rows sorted by first field, for bsearch */
    size_t n;
} index_t;

static int cmp_row_ptr (const void *a, const void *b)
{
    return strcmp ((*(const row_t *const *) a)->f[0], (*(const row_t *const *) b)->f[0]);
}

static index_t make_index (const scan_t *s, const char *sec)
{
    index_t ix = {malloc (s->n * sizeof (row_t *) + 1), 0};
    for (size_t i = 0; i < s->n; i++)
        if (strcmp (s->rows[i].sec, sec) == 0)
            ix.by_name[ix.n++] = &s->rows[i];
    qsort (ix.by_name, ix.n, sizeof *ix.by_name, cmp_row_ptr);
    return ix;
}

static const row_t *index_find (const index_t *ix, const char *name)
{
    row_t key;
    strcpy (key.f[0], name);
    const row_t *kp = &key;
    const row_t **hit = bsearch (&kp, ix->by_name, ix->n, sizeof *ix->by_name, cmp_row_ptr);
    return hit ? *hit : NULL;
}

/* Everything the import of a model must satisfy, checked against the scan. */
static void check_model (const char *path, const area_t *a, const swmm_report_t *r,
                         double unit, double max_d)
{
    scan_t s = scan (path);
    assert_int_equal (r->junctions, scan_count (&s, "JUNCTIONS"));
    assert_int_equal (r->outfalls, scan_count (&s, "OUTFALLS"));
    assert_int_equal (r->storage, scan_count (&s, "STORAGE"));
    assert_int_equal (r->conduits, scan_count (&s, "CONDUITS"));
    assert_int_equal (r->pumps, scan_count (&s, "PUMPS"));
    assert_int_equal (r->coordinates, scan_count (&s, "COORDINATES"));
    assert_int_equal (r->vertices, scan_count (&s, "VERTICES"));
    uint32_t nodes = r->junctions + r->outfalls + r->storage + r->dividers;
    assert_int_equal (a->n_sewer_nodes, nodes);
    assert_int_equal (a->n_conduits, r->conduits + scan_count (&s, "ORIFICES")
                                         + scan_count (&s, "WEIRS") + scan_count (&s, "OUTLETS"));
    assert_int_equal (a->n_pumps, r->pumps);
    assert_int_equal (area_validate (a, err, sizeof err), 0);

    index_t coords = make_index (&s, "COORDINATES"), conduits = make_index (&s, "CONDUITS");
    index_t pumps = make_index (&s, "PUMPS");
    /* Vertex rows per conduit, in file order, walked with a cursor each. */
    uint32_t on_conduits = 0, on_pumps = 0;
    uint32_t *cursor = calloc (a->n_conduits + 1, sizeof *cursor);
    assert_int_equal (r->n_links, a->n_conduits);
    for (uint32_t c = 0; c < a->n_conduits; c++)
        cursor[c] = a->conduit_vert[c] + 1;
    uint32_t first_conduit = 0;
    while (first_conduit < s.n && strcmp (s.rows[first_conduit].sec, "CONDUITS") != 0)
        first_conduit++;
    for (size_t i = 0; i < s.n; i++) {
        const row_t *v = &s.rows[i];
        if (strcmp (v->sec, "VERTICES") != 0)
            continue;
        if (index_find (&pumps, v->f[0])) {
            on_pumps++;
            continue;
        }
        const row_t *cr = index_find (&conduits, v->f[0]);
        if (!cr)
            continue;
        on_conduits++;
        /* conduits are stored in file order, first of all links here */
        uint32_t c = (uint32_t) (cr - s.rows) - first_conduit;
        assert_string_equal (r->link_name[c], v->f[0]);
        assert_true (cursor[c] < a->conduit_vert[c + 1] - 1);
        assert_true (fabs (a->vert_x[cursor[c]] - atof (v->f[1]) * unit) < 1e-6);
        assert_true (fabs (a->vert_y[cursor[c]] - atof (v->f[2]) * unit) < 1e-6);
        cursor[c]++;
    }
    assert_int_equal (r->vertices_on_pumps, on_pumps);
    assert_int_equal (a->n_vertices, 2 * a->n_conduits + on_conduits);
    for (uint32_t c = 0; c < a->n_conduits; c++) {
        assert_int_equal (cursor[c], a->conduit_vert[c + 1] - 1); /* every interior filled */
        const row_t *cr = index_find (&conduits, r->link_name[c]);
        assert_non_null (cr);
        const row_t *f = index_find (&coords, cr->f[1]), *t = index_find (&coords, cr->f[2]);
        assert_non_null (f);
        assert_non_null (t);
        uint32_t v0 = a->conduit_vert[c], v1 = a->conduit_vert[c + 1] - 1;
        assert_true (fabs (a->vert_x[v0] - atof (f->f[1]) * unit) < 1e-6);
        assert_true (fabs (a->vert_y[v0] - atof (f->f[2]) * unit) < 1e-6);
        assert_true (fabs (a->vert_x[v1] - atof (t->f[1]) * unit) < 1e-6);
        assert_true (fabs (a->vert_y[v1] - atof (t->f[2]) * unit) < 1e-6);
        /* the stored ends are the stored sewer nodes of the same names */
        assert_string_equal (r->node_name[a->conduit_from[c]], cr->f[1]);
        assert_string_equal (r->node_name[a->conduit_to[c]], cr->f[2]);
        assert_true (a->vert_x[v0] == a->sewer_x[a->conduit_from[c]]);
        assert_true (a->vert_y[v1] == a->sewer_y[a->conduit_to[c]]);
        double len = 0;
        for (uint32_t v = v0 + 1; v <= v1; v++)
            len += hypot (a->vert_x[v] - a->vert_x[v - 1], a->vert_y[v] - a->vert_y[v - 1]);
        assert_true (len > 0);
        assert_true (fabs (a->conduit_length[c] - len) <= 1e-9 * len);
    }
    for (uint32_t p = 0; p < a->n_pumps; p++) {
        const row_t *pr = index_find (&pumps, r->pump_name[p]);
        assert_non_null (pr);
        assert_string_equal (r->node_name[a->pump_node[p]], pr->f[1]);
        assert_string_equal (r->node_name[r->pump_outlet[p]], pr->f[2]);
        const row_t *w = index_find (&coords, pr->f[1]);
        uint32_t want = brute_nearest (a, atof (w->f[1]) * unit, atof (w->f[2]) * unit, max_d);
        assert_int_equal (a->pump_power_node[p], want);
    }
    assert_int_equal (r->pumps_mapped_nearest, a->n_pumps);
    /* distinct pump from-nodes */
    uint32_t wells = 0;
    for (size_t i = 0; i < pumps.n; i++) {
        bool seen = false;
        for (size_t j = 0; j < i && !seen; j++)
            seen = strcmp (pumps.by_name[i]->f[1], pumps.by_name[j]->f[1]) == 0;
        wells += !seen;
    }
    assert_int_equal (r->wet_wells, wells);
    assert_int_equal (r->pumps_unmapped, 0);
    free (cursor);
    free (coords.by_name);
    free (conduits.by_name);
    free (pumps.by_name);
    free (s.rows);
}

/* The scaled extent of a model's coordinates, from the scan. */
static void model_extent (const char *path, double unit, double *box)
{
    scan_t s = scan (path);
    box[0] = box[1] = INFINITY;
    box[2] = box[3] = -INFINITY;
    for (size_t i = 0; i < s.n; i++)
        if (strcmp (s.rows[i].sec, "COORDINATES") == 0 || strcmp (s.rows[i].sec, "VERTICES") == 0) {
            double x = atof (s.rows[i].f[1]) * unit, y = atof (s.rows[i].f[2]) * unit;
            box[0] = fmin (box[0], x);
            box[1] = fmin (box[1], y);
            box[2] = fmax (box[2], x);
            box[3] = fmax (box[3], y);
        }
    free (s.rows);
}

static void opts_ft (swmm_opts_t *o)
{
    swmm_opts_defaults (o);
    o->coord_unit_m = SWMM_US_SURVEY_FOOT_M;
    o->length_unit_m = SWMM_US_SURVEY_FOOT_M;
}

/* ---- bundled models -------------------------------------------------------- */

static void test_pump_control (void **state)
{
    (void) state;
    char path[512];
    data_path ("pump-control/Pump_Control_Model.inp", path, sizeof path);
    double box[4];
    model_extent (path, SWMM_US_SURVEY_FOOT_M, box);
    area_t *a = grid_area (box[0] - 200, box[1] - 200, box[2] + 200, box[3] + 200, 100);
    swmm_opts_t o;
    opts_ft (&o);
    swmm_report_t r;
    int rc = swmm_import (path, &o, a, &r, err, sizeof err);
    if (rc)
        fail_msg ("%s", err);
    /* SOURCE.txt: JUNCTIONS 31, CONDUITS 32, PUMPS 1, STORAGE 1, OUTFALLS 2 */
    assert_int_equal (r.junctions, 31);
    assert_int_equal (r.conduits, 32);
    assert_int_equal (r.pumps, 1);
    assert_int_equal (r.storage, 1);
    assert_int_equal (r.outfalls, 2);
    assert_int_equal (r.coordinates, 34);
    assert_int_equal (r.wet_wells, 1);
    assert_int_equal (r.vertices, 0);
    check_model (path, a, &r, SWMM_US_SURVEY_FOOT_M, o.max_pump_distance_m);
    assert_string_equal (r.pump_name[0], "PUMP1");
    assert_string_equal (r.node_name[a->pump_node[0]], "SU1");
    assert_int_equal (r.node_kind[a->pump_node[0]], SWMM_NODE_STORAGE);
    assert_true (r.sections_skipped > 5); /* TITLE, OPTIONS, XSECTIONS, CONTROLS, ... */
    swmm_report_free (&r);
    area_destroy (&a);

    /* The Length column instead of the polyline: KRO1014-KRO1013 is 500 ft. */
    a = grid_area (box[0] - 200, box[1] - 200, box[2] + 200, box[3] + 200, 100);
    o.length_source = SWMM_LENGTH_COLUMN;
    assert_int_equal (swmm_import (path, &o, a, &r, err, sizeof err), 0);
    uint32_t c;
    for (c = 0; c < a->n_conduits; c++)
        if (strcmp (r.link_name[c], "KRO1014-KRO1013") == 0)
            break;
    assert_true (c < a->n_conduits);
    assert_true (fabs (a->conduit_length[c] - 500 * SWMM_US_SURVEY_FOOT_M) < 1e-9);
    assert_int_equal (r.length_fallbacks, 0);
    swmm_report_free (&r);
    area_destroy (&a);
}

/* Imports path twice more: identical arrays; then once onto an area that
 * already has the layer: refused. */
static void check_repeatable (const char *path, const swmm_opts_t *o, area_t *a,
                              const double *box, double step)
{
    area_t *b = grid_area (box[0] - 500, box[1] - 500, box[2] + 500, box[3] + 500, step);
    swmm_report_t r2;
    assert_int_equal (swmm_import (path, o, b, &r2, err, sizeof err), 0);
    assert_int_equal (b->n_vertices, a->n_vertices);
    assert_int_equal (b->n_conduits, a->n_conduits);
    assert_int_equal (b->n_pumps, a->n_pumps);
    assert_memory_equal (a->vert_x, b->vert_x, a->n_vertices * sizeof (double));
    assert_memory_equal (a->vert_y, b->vert_y, a->n_vertices * sizeof (double));
    assert_memory_equal (a->conduit_length, b->conduit_length, a->n_conduits * sizeof (double));
    assert_memory_equal (a->conduit_from, b->conduit_from, a->n_conduits * sizeof (uint32_t));
    assert_memory_equal (a->pump_power_node, b->pump_power_node, a->n_pumps * sizeof (uint32_t));
    swmm_report_free (&r2);
    area_destroy (&b);

    /* A second import onto an area that now has a sewer layer is refused. */
    assert_int_equal (swmm_import (path, o, a, &r2, err, sizeof err), -1);
    assert_non_null (strstr (err, "already has a sewer layer"));
    swmm_report_free (&r2);
}

static uint32_t find_name (char **names, uint32_t n, const char *name)
{
    for (uint32_t i = 0; i < n; i++)
        if (strcmp (names[i], name) == 0)
            return i;
    fail_msg ("'%s' was not stored", name);
    return UINT32_MAX;
}

/* The hand-written model (tests/data/swmm/handmade/SOURCE.txt): what the
 * real NCIMM sewer checked here before it was dropped for want of a
 * licence, on a file small enough to know by heart. */
static void test_handmade (void **state)
{
    (void) state;
    char path[512];
    data_path ("handmade/Lift_Stations.inp", path, sizeof path);
    double box[4];
    model_extent (path, SWMM_US_SURVEY_FOOT_M, box);
    area_t *a = grid_area (box[0] - 500, box[1] - 500, box[2] + 500, box[3] + 500, 250);
    swmm_opts_t o;
    opts_ft (&o);
    swmm_report_t r;
    int rc = swmm_import (path, &o, a, &r, err, sizeof err);
    if (rc)
        fail_msg ("%s", err);
    /* SOURCE.txt: JUNCTIONS 14, OUTFALLS 2, STORAGE 4, CONDUITS 16, PUMPS 4,
     * COORDINATES 20, VERTICES 11 of which 3 on pumps, 13 skipped sections */
    assert_int_equal (r.junctions, 14);
    assert_int_equal (r.outfalls, 2);
    assert_int_equal (r.storage, 4);
    assert_int_equal (r.conduits, 16);
    assert_int_equal (r.pumps, 4);
    assert_int_equal (r.coordinates, 20);
    assert_int_equal (r.vertices, 11);
    assert_int_equal (r.vertices_on_pumps, 3);
    assert_int_equal (r.vertices_unmatched, 0);
    assert_int_equal (r.sections_skipped, 13);
    /* 4 storage nodes, but 13-EQ has no pump and 12-1WW holds two: 3 wet wells. */
    assert_int_equal (r.wet_wells, 3);
    assert_int_equal (r.nodes_dropped, 0);
    check_model (path, a, &r, SWMM_US_SURVEY_FOOT_M, o.max_pump_distance_m);
    /* 16 conduits: 2 polyline ends each plus the 8 vertex rows on conduits. */
    assert_int_equal (a->n_vertices, 2 * 16 + 8);

    uint32_t p1 = find_name (r.pump_name, r.n_pumps, "12-1PUMP");
    uint32_t p2 = find_name (r.pump_name, r.n_pumps, "12-2PUMP");
    assert_int_equal (a->pump_node[p1], a->pump_node[p2]);
    assert_string_equal (r.node_name[a->pump_node[p1]], "12-1WW");
    uint32_t eq = find_name (r.node_name, r.n_nodes, "13-EQ");
    assert_int_equal (r.node_kind[eq], SWMM_NODE_STORAGE);
    for (uint32_t p = 0; p < a->n_pumps; p++)
        assert_true (a->pump_node[p] != eq);
    /* Conduit 101 joins junctions 101 and 102: names of links and nodes are
     * separate. */
    uint32_t c101 = find_name (r.link_name, r.n_links, "101");
    assert_string_equal (r.node_name[a->conduit_from[c101]], "101");
    assert_string_equal (r.node_name[a->conduit_to[c101]], "102");
    /* Conduit 103: 1000 ft straight between two 45-degree legs of
     * 500 sqrt(2) ft; 4 polyline vertices. */
    uint32_t c103 = find_name (r.link_name, r.n_links, "103");
    assert_int_equal (a->conduit_vert[c103 + 1] - a->conduit_vert[c103], 4);
    assert_true (fabs (a->conduit_length[c103] - (1000 + 1000 * sqrt (2.0)) * SWMM_US_SURVEY_FOOT_M)
                 < 1e-6);
    /* The remote station's pump: 40-1WW at (1044000, 506000) ft on a
     * 250 m lattice from box[0] - 500, box[1] - 500. */
    uint32_t p4 = find_name (r.pump_name, r.n_pumps, "40-1PUMP");
    double wx = 1044000 * SWMM_US_SURVEY_FOOT_M, wy = 506000 * SWMM_US_SURVEY_FOOT_M;
    uint32_t bus = a->pump_power_node[p4];
    assert_true (hypot (a->node_x[bus] - wx, a->node_y[bus] - wy) <= 250 * sqrt (0.5) + 1e-9);
    check_repeatable (path, &o, a, box, 250);
    swmm_report_free (&r);
    area_destroy (&a);
}

/* Writes the sewer layer of area c as a SWMM file in US survey feet:
 * nodes and conduits named by their index (so that link names repeat node
 * names, as in real models), wet wells as [STORAGE], sinks as [OUTFALLS],
 * each pump from its wet well to where its force main ends, interior
 * polyline points as [VERTICES]. */
static void write_sewer_inp (const area_t *c, const char *path)
{
    const double ft = SWMM_US_SURVEY_FOOT_M;
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    uint8_t *kind = calloc (c->n_sewer_nodes, 1); /* 0 junction, 1 outfall, 2 storage */
    assert_non_null (kind);
    for (uint32_t n = 0; n < c->n_sewer_nodes; n++)
        kind[n] = 1;
    for (uint32_t k = 0; k < c->n_conduits; k++)
        kind[c->conduit_from[k]] = 0;
    for (uint32_t p = 0; p < c->n_pumps; p++)
        kind[c->pump_node[p]] = 2;
    fprintf (f, "[TITLE]\nsynthetic sewer, US survey feet\n\n[OPTIONS]\nFLOW_UNITS GPM\n");
    const char *sec[3] = {"[JUNCTIONS]", "[OUTFALLS]", "[STORAGE]"};
    const char *rest[3] = {"0 8 0 0 0", "0 FREE NO", "0 20 0 FUNCTIONAL 0 0 50 0 0"};
    for (int s = 0; s < 3; s++) {
        fprintf (f, "\n%s\n", sec[s]);
        for (uint32_t n = 0; n < c->n_sewer_nodes; n++)
            if (kind[n] == s)
                fprintf (f, "%u %s\n", n, rest[s]);
    }
    fprintf (f, "\n[CONDUITS]\n");
    for (uint32_t k = 0; k < c->n_conduits; k++)
        fprintf (f, "%u %u %u %.6f 0.013 0 0 0 0\n", k, c->conduit_from[k], c->conduit_to[k],
                 c->conduit_length[k] / ft);
    fprintf (f, "\n[PUMPS]\n");
    for (uint32_t p = 0; p < c->n_pumps; p++) {
        uint32_t w = c->pump_node[p], to = UINT32_MAX;
        for (uint32_t k = 0; k < c->n_conduits && to == UINT32_MAX; k++)
            if (c->conduit_from[k] == w)
                to = c->conduit_to[k];
        assert_true (to != UINT32_MAX);
        fprintf (f, "PUMP%u %u %u * ON 4 1\n", p, w, to);
    }
    fprintf (f, "\n[COORDINATES]\n");
    for (uint32_t n = 0; n < c->n_sewer_nodes; n++)
        fprintf (f, "%u %.17g %.17g\n", n, c->sewer_x[n] / ft, c->sewer_y[n] / ft);
    fprintf (f, "\n[VERTICES]\n");
    for (uint32_t k = 0; k < c->n_conduits; k++)
        for (uint32_t v = c->conduit_vert[k] + 1; v + 1 < c->conduit_vert[k + 1]; v++)
            fprintf (f, "%u %.17g %.17g\n", k, c->vert_x[v] / ft, c->vert_y[v] / ft);
    fclose (f);
    free (kind);
}

/* City scale: the synthetic city's sewer (synth.h: 35 lift stations, about
 * 12,000 conduits with bends) as an .inp in US survey feet must come back
 * as the generator's own arrays, and fast. */
static void test_synthetic_city (void **state)
{
    (void) state;
    area_t *c = synth_area ("city", 7, err, sizeof err);
    if (!c)
        fail_msg ("%s", err);
    char path[512];
    tmp_path ("city.inp", path, sizeof path);
    write_sewer_inp (c, path);
    double box[4];
    model_extent (path, SWMM_US_SURVEY_FOOT_M, box);
    area_t *a = grid_area (box[0] - 500, box[1] - 500, box[2] + 500, box[3] + 500, 250);
    swmm_opts_t o;
    opts_ft (&o);
    swmm_report_t r;
    clock_t t0 = clock ();
    int rc = swmm_import (path, &o, a, &r, err, sizeof err);
    double secs = (double) (clock () - t0) / CLOCKS_PER_SEC;
    if (rc)
        fail_msg ("%s", err);
    assert_true (secs < 5.0);
    assert_int_equal (r.pumps, 35);
    assert_int_equal (r.pumps, c->n_pumps);
    assert_int_equal (r.storage, c->n_pumps); /* one wet well per sewershed */
    assert_int_equal (r.wet_wells, c->n_pumps);
    assert_int_equal (r.junctions + r.outfalls + r.storage, c->n_sewer_nodes);
    assert_int_equal (r.conduits, c->n_conduits);
    assert_true (r.conduits > 10000);
    assert_int_equal (r.vertices, c->n_vertices - 2 * c->n_conduits);
    assert_int_equal (r.nodes_dropped, 0);
    check_model (path, a, &r, SWMM_US_SURVEY_FOOT_M, o.max_pump_distance_m);
    /* The generator's geometry, through feet and back. */
    assert_int_equal (a->n_sewer_nodes, c->n_sewer_nodes);
    assert_int_equal (a->n_vertices, c->n_vertices);
    assert_memory_equal (a->conduit_vert, c->conduit_vert, (c->n_conduits + 1) * sizeof (uint32_t));
    for (uint32_t v = 0; v < c->n_vertices; v++) {
        assert_true (fabs (a->vert_x[v] - c->vert_x[v]) < 1e-6);
        assert_true (fabs (a->vert_y[v] - c->vert_y[v]) < 1e-6);
    }
    for (uint32_t k = 0; k < c->n_conduits; k++) {
        assert_int_equal (strtoul (r.node_name[a->conduit_from[k]], NULL, 10), c->conduit_from[k]);
        assert_int_equal (strtoul (r.node_name[a->conduit_to[k]], NULL, 10), c->conduit_to[k]);
        assert_true (fabs (a->conduit_length[k] - c->conduit_length[k]) <= 1e-9 * c->conduit_length[k]);
    }
    for (uint32_t p = 0; p < c->n_pumps; p++)
        assert_int_equal (strtoul (r.node_name[a->pump_node[p]], NULL, 10), c->pump_node[p]);
    check_repeatable (path, &o, a, box, 250);
    swmm_report_free (&r);
    area_destroy (&a);
    area_destroy (&c);
}

/* ---- pump mapping ----------------------------------------------------------- */

/* Four wet wells with pumps, a junction line and one outfall, in metres. */
static const char *s_hand_inp =
    "[TITLE]\nhand-built pump mapping case\n\n"
    "[JUNCTIONS]\n;;Name Elev\nJ1 10\nJ2 9\n"
    "[OUTFALLS]\nO1 0 FREE\n"
    "[STORAGE]\nW1 0 10 0 FUNCTIONAL 0 0 50\nW2 0 10 0 FUNCTIONAL 0 0 50\n"
    "W3 0 10 0 FUNCTIONAL 0 0 50\nW4 0 10 0 FUNCTIONAL 0 0 50\n"
    "[CONDUITS]\nC1 J1 J2 0 0.01 0 0\nC2 J2 O1 55 0.01 0 0\n"
    "[PUMPS]\nP1 W1 J1 * ON\nP2 W2 J1 * ON\nP3 W3 J1 * ON\nP4 W4 J1 * ON\n"
    "[COORDINATES]\nJ1 0 300\nJ2 0 350\nO1 30 340\n"
    "W1 10 10\nW2 90 5\nW3 100 100\nW4 600 600\n";

/* Buses 0..3 at (0,0), (100,0), (0,100), (1000,1000). */
static const double s_hand_bus[] = {0, 0, 100, 0, 0, 100, 1000, 1000};

static void test_nearest_hand (void **state)
{
    (void) state;
    char path[512];
    tmp_path ("hand.inp", path, sizeof path);
    spit (path, s_hand_inp, strlen (s_hand_inp));
    area_t *a = point_area (s_hand_bus, 4);
    swmm_opts_t o;
    swmm_opts_defaults (&o);
    swmm_report_t r;

    /* Default: P4 is 565.7 m from bus 3, beyond 500 m: refused, named. */
    assert_int_equal (swmm_import (path, &o, a, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "P4 (nearest bus 565.7 m)"));
    assert_null (strstr (err, "P3"));
    assert_int_equal (r.pumps_unmapped, 1);
    assert_string_equal (r.unmapped_names[0], "P4");
    assert_true (fabs (r.unmapped_distance_m[0] - sqrt (2.0) * 400) < 1e-9);
    assert_null (a->sewer_x);
    swmm_report_free (&r);

    /* Dropping: three pumps stored, P4 reported. */
    o.unmapped = SWMM_UNMAPPED_DROP;
    assert_int_equal (swmm_import (path, &o, a, &r, err, sizeof err), 0);
    assert_int_equal (a->n_pumps, 3);
    assert_int_equal (r.pumps_unmapped, 1);
    assert_string_equal (r.unmapped_names[0], "P4");
    assert_string_equal (r.pump_name[0], "P1");
    assert_int_equal (a->pump_power_node[0], 0); /* (10,10): bus 0 at 14.1 m */
    assert_int_equal (a->pump_power_node[1], 1); /* (90,5): bus 1 at 11.2 m */
    assert_int_equal (a->pump_power_node[2], 1); /* (100,100): buses 1 and 2 tie at 100 m */
    assert_string_equal (r.node_name[a->pump_node[2]], "W3");
    assert_int_equal (r.wet_wells, 4);
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    swmm_report_free (&r);
    area_destroy (&a);

    /* With 600 m, P4 maps to bus 3. */
    a = point_area (s_hand_bus, 4);
    o.unmapped = SWMM_UNMAPPED_FAIL;
    o.max_pump_distance_m = 600;
    assert_int_equal (swmm_import (path, &o, a, &r, err, sizeof err), 0);
    assert_int_equal (a->n_pumps, 4);
    assert_int_equal (a->pump_power_node[3], 3);
    assert_true (fabs (r.max_mapped_distance_m - sqrt (2.0) * 400) < 1e-9);
    swmm_report_free (&r);
    area_destroy (&a);
}

/* 300 pumps at random points against 3000 random buses: the grid search
 * must agree with brute force, unmapped ones included. */
static void test_nearest_random (void **state)
{
    (void) state;
    uint64_t s = 12345;
#define RND() ((s = s * 6364136223846793005ull + 1442695040888963407ull), (double) (s >> 11) / 9007199254740992.0)
    enum { NB = 3000, NP = 300 };
    double *bus = malloc (2 * NB * sizeof *bus);
    for (int i = 0; i < NB; i++) {
        bus[2 * i] = RND () * 20000;
        bus[2 * i + 1] = RND () * 15000;
    }
    area_t *a = point_area (bus, NB);
    size_t cap = 128 * (NP + 10);
    char *inp = malloc (cap), *p = inp;
    p += sprintf (p, "[JUNCTIONS]\nJ1 0\nJ2 0\n[CONDUITS]\nC1 J1 J2 10 0.01 0 0\n[STORAGE]\n");
    for (int i = 0; i < NP; i++)
        p += sprintf (p, "W%d 0 10 0 FUNCTIONAL 0 0 50\n", i);
    p += sprintf (p, "[PUMPS]\n");
    for (int i = 0; i < NP; i++)
        p += sprintf (p, "P%d W%d J1 * ON\n", i, i);
    double *wx = malloc (2 * NP * sizeof *wx);
    p += sprintf (p, "[COORDINATES]\nJ1 0 0\nJ2 5 5\n");
    for (int i = 0; i < NP; i++) {
        wx[2 * i] = RND () * 22000 - 1000;
        wx[2 * i + 1] = RND () * 17000 - 1000;
        p += sprintf (p, "W%d %.17g %.17g\n", i, wx[2 * i], wx[2 * i + 1]);
    }
    char path[512];
    tmp_path ("random.inp", path, sizeof path);
    spit (path, inp, (size_t) (p - inp));
    swmm_opts_t o;
    swmm_opts_defaults (&o);
    o.max_pump_distance_m = 150;
    o.unmapped = SWMM_UNMAPPED_DROP;
    swmm_report_t r;
    assert_int_equal (swmm_import (path, &o, a, &r, err, sizeof err), 0);
    uint32_t k = 0, u = 0;
    for (int i = 0; i < NP; i++) {
        uint32_t want = brute_nearest (a, wx[2 * i], wx[2 * i + 1], 150);
        char name[16];
        snprintf (name, sizeof name, "P%d", i);
        if (want == UINT32_MAX) {
            assert_true (u < r.pumps_unmapped);
            assert_string_equal (r.unmapped_names[u], name);
            u++;
        } else {
            assert_true (k < a->n_pumps);
            assert_string_equal (r.pump_name[k], name);
            assert_int_equal (a->pump_power_node[k], want);
            k++;
        }
    }
    assert_int_equal (k, a->n_pumps);
    assert_int_equal (u, r.pumps_unmapped);
    assert_true (u > 10 && k > 10); /* both branches exercised at this density */
    swmm_report_free (&r);
    area_destroy (&a);
    free (inp);
    free (bus);
    free (wx);
#undef RND
}

static int import_with_table (const char *table, swmm_report_t *r, area_t **ap)
{
    char path[512], csv[512];
    tmp_path ("hand.inp", path, sizeof path);
    spit (path, s_hand_inp, strlen (s_hand_inp));
    tmp_path ("map.csv", csv, sizeof csv);
    spit (csv, table, strlen (table));
    *ap = point_area (s_hand_bus, 4);
    swmm_opts_t o;
    swmm_opts_defaults (&o);
    o.pump_map_csv = csv;
    return swmm_import (path, &o, *ap, r, err, sizeof err);
}

static void test_explicit_table (void **state)
{
    (void) state;
    swmm_report_t r;
    area_t *a;
    /* P1 to a far bus by index, P4 (otherwise unmapped) by a point near bus
     * 2, P2 and P3 by the nearest-bus rule. */
    int rc = import_with_table ("pump,bus\n# the feeder of P1 is bus 3\nP1,3\n\"P4\", 5, 95\n", &r, &a);
    if (rc)
        fail_msg ("%s", err);
    assert_int_equal (a->n_pumps, 4);
    assert_int_equal (a->pump_power_node[0], 3);
    assert_int_equal (a->pump_power_node[1], 1);
    assert_int_equal (a->pump_power_node[2], 1);
    assert_int_equal (a->pump_power_node[3], 2);
    assert_int_equal (r.pumps_mapped_explicit, 2);
    assert_int_equal (r.pumps_mapped_nearest, 2);
    assert_int_equal (r.pumps_unmapped, 0);
    swmm_report_free (&r);
    area_destroy (&a);

    struct {
        const char *table, *want1, *want2;
    } bad[] = {
        {"P1,3\nPX,1\nP4,2\n", "map.csv:2:", "pump 'PX' is not defined"},
        {"C2,1\n", "map.csv:1:", "'C2' is a conduit"},
        {"P4,4\n", "map.csv:1:", "bus index 4 is not a power node"},
        {"P4,1.5\n", "map.csv:1:", "bus index 1.5"},
        {"P4,2\np4,1\n", "map.csv:2:", "mapped twice"},
        {"P4,2\nP1\n", "map.csv:2:", "expected 'pump,bus_index'"},
        {"P4,5000,5000\n", "map.csv:1:", "no power bus within 500 m"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal (import_with_table (bad[i].table, &r, &a), -1);
        if (!strstr (err, bad[i].want1) || !strstr (err, bad[i].want2))
            fail_msg ("table %zu: got '%s'", i, err);
        assert_null (a->sewer_x);
        assert_int_equal (a->n_pumps, 0);
        swmm_report_free (&r);
        area_destroy (&a);
    }
}

/* ---- bad files ------------------------------------------------------------- */

static uint32_t line_of (const char *text, const char *at)
{
    uint32_t n = 1;
    for (const char *p = text; p < at; p++)
        n += *p == '\n';
    return n;
}

/* Imports text as bad.inp onto a fresh area; expects failure with
 * "bad.inp:LINE:" and want in the message and the area untouched. */
static void expect_bad (const char *text, size_t len, uint32_t line, const char *want,
                        const swmm_opts_t *o)
{
    char path[512], prefix[600];
    tmp_path ("bad.inp", path, sizeof path);
    spit (path, text, len);
    area_t *a = point_area (s_hand_bus, 4);
    area_t *copy = point_area (s_hand_bus, 4);
    swmm_report_t r;
    assert_int_equal (swmm_import (path, o, a, &r, err, sizeof err), -1);
    snprintf (prefix, sizeof prefix, "%s:%u: ", path, line);
    if (strncmp (err, prefix, strlen (prefix)) != 0 || !strstr (err, want))
        fail_msg ("want '%s...%s', got '%s'", prefix, want, err);
    assert_null (a->sewer_x);
    assert_int_equal (a->n_sewer_nodes + a->n_conduits + a->n_vertices + a->n_pumps, 0);
    assert_memory_equal (a->node_x, copy->node_x, 4 * sizeof (double));
    assert_memory_equal (a->edge_to, copy->edge_to, 3 * sizeof (uint32_t));
    swmm_report_free (&r);
    area_destroy (&a);
    area_destroy (&copy);
}

static char *replace (const char *text, const char *from, const char *to, const char **at)
{
    const char *hit = strstr (text, from);
    assert_non_null (hit);
    size_t n = strlen (text), a = (size_t) (hit - text), f = strlen (from), t = strlen (to);
    char *out = malloc (n - f + t + 1);
    memcpy (out, text, a);
    memcpy (out + a, to, t);
    strcpy (out + a + t, hit + f);
    *at = out + a;
    return out;
}

static void test_bad_files (void **state)
{
    (void) state;
    char src[512];
    char *good = slurp (data_path ("pump-control/Pump_Control_Model.inp", src, sizeof src));
    swmm_opts_t o;
    opts_ft (&o);
    const char *at;

    /* Truncated in the middle of a conduit row: 3 fields left. */
    const char *cut = strstr (good, "KRO1008-KRO1009  KRO1008          KRO1009");
    assert_non_null (cut);
    size_t len = (size_t) (cut - good) + strlen ("KRO1008-KRO1009  KRO1008          KRO10");
    expect_bad (good, len, line_of (good, cut), "[CONDUITS] KRO1008-KRO1009: 3 fields", &o);

    /* Truncated at a row boundary: the nodes never got coordinates. */
    const char *eol = strchr (cut, '\n');
    const char *first = strstr (good, "KRO3001-KRO3002");
    expect_bad (good, (size_t) (eol + 1 - good), line_of (good, first),
                "from-node 'KRO3001' has no entry in [COORDINATES]", &o);

    /* A conduit to an undefined node. */
    char *t = replace (good, "KRO1014-KRO1013  KRO1014          KRO1013",
                       "KRO1014-KRO1013  KRO1014          J99    ", &at);
    expect_bad (t, strlen (t), line_of (t, at),
                "[CONDUITS] KRO1014-KRO1013: to-node 'J99' is not defined", &o);
    free (t);

    /* A malformed section header. */
    t = replace (good, "[PUMPS]", "[PUMPS", &at);
    expect_bad (t, strlen (t), line_of (t, at), "malformed section header '[PUMPS'", &o);
    free (t);

    /* A non-numeric coordinate. */
    t = replace (good, "KRO3001          1362408.250", "KRO3001          13624O8.250", &at);
    expect_bad (t, strlen (t), line_of (t, at), "[COORDINATES] KRO3001: X-Coord '13624O8.250'", &o);
    free (t);

    /* Garbage before the first section. */
    size_t gl = strlen (good);
    char *g = malloc (gl + 64);
    sprintf (g, ";; a comment is fine\nhello world\n%s", good);
    expect_bad (g, strlen (g), 2, "content outside any section", &o);
    free (g);

    /* An unknown section is refused, or skipped when allowed. */
    t = replace (good, "[PUMPS]", "[FROBS]\nX 1 2\n[PUMPS]", &at);
    expect_bad (t, strlen (t), line_of (t, at), "unknown section [FROBS]", &o);
    {
        char path[512];
        tmp_path ("unknown.inp", path, sizeof path);
        spit (path, t, strlen (t));
        double box[4];
        model_extent (src, SWMM_US_SURVEY_FOOT_M, box);
        area_t *a = grid_area (box[0] - 200, box[1] - 200, box[2] + 200, box[3] + 200, 100);
        swmm_report_t r, r0;
        swmm_opts_t o2 = o;
        o2.allow_unknown_sections = true;
        assert_int_equal (swmm_import (path, &o2, a, &r, err, sizeof err), 0);
        area_t *b = grid_area (box[0] - 200, box[1] - 200, box[2] + 200, box[3] + 200, 100);
        assert_int_equal (swmm_import (src, &o, b, &r0, err, sizeof err), 0);
        assert_int_equal (r.sections_skipped, r0.sections_skipped + 1);
        assert_int_equal (a->n_conduits, 32);
        swmm_report_free (&r);
        swmm_report_free (&r0);
        area_destroy (&a);
        area_destroy (&b);
    }
    free (t);

    /* Duplicate names, SWMM's case-insensitive way. */
    t = replace (good, "KRO1002          594.89", "kro1003          594.89", &at);
    expect_bad (t, strlen (t), line_of (t, strstr (t, "KRO1003          594.73")),
                "node already defined at line", &o);
    free (t);
    free (good);
}

static void test_names_and_lengths (void **state)
{
    (void) state;
    /* Node names resolve case-insensitively; a conduit between two nodes
     * drawn at one point takes its Length column; one with neither fails. */
    const char *inp =
        "[JUNCTIONS]\nJ1 1\nJ2 1\n\"J 3\" 1\n[OUTFALLS]\nO1 0 FREE\n"
        "[CONDUITS]\nC1 j1 J2 40 0.01 0 0\nC2 J2 \"J 3\" 30 0.01 0 0 ; trailing comment\n"
        "C3 \"J 3\" o1 0 0.01 0 0\n"
        "[COORDINATES]\nJ1 0 0\nJ2 0 0\n\"J 3\" 0 30\nO1 40 30\n[VERTICES]\nC3 20 45\nUNKNOWN 1 1\n";
    char path[512];
    tmp_path ("names.inp", path, sizeof path);
    spit (path, inp, strlen (inp));
    area_t *a = point_area (s_hand_bus, 4);
    swmm_report_t r;
    swmm_opts_t o;
    swmm_opts_defaults (&o);
    o.length_unit_m = 0.5;
    int rc = swmm_import (path, &o, a, &r, err, sizeof err);
    if (rc)
        fail_msg ("%s", err);
    assert_int_equal (a->n_conduits, 3);
    assert_true (fabs (a->conduit_length[0] - 20.0) < 1e-12); /* 40 x 0.5: zero polyline */
    assert_true (fabs (a->conduit_length[1] - 30.0) < 1e-12); /* polyline */
    assert_true (fabs (a->conduit_length[2] - 50.0) < 1e-12); /* 25 + 25 via (20,45) */
    assert_int_equal (r.length_fallbacks, 1);
    assert_int_equal (r.vertices_unmatched, 1);
    assert_string_equal (r.node_name[2], "J 3");
    assert_int_equal (a->conduit_to[2], 3);
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    swmm_report_free (&r);
    area_destroy (&a);

    const char *zero = "[JUNCTIONS]\nJ1 1\nJ2 1\n[CONDUITS]\nC1 J1 J2 0 0.01 0 0\n"
                       "[COORDINATES]\nJ1 5 5\nJ2 5 5\n";
    expect_bad (zero, strlen (zero), 5, "[CONDUITS] C1: zero length", &o);
    const char *self = "[JUNCTIONS]\nJ1 1\n[CONDUITS]\nC1 J1 j1 3 0.01 0 0\n[COORDINATES]\nJ1 5 5\n";
    expect_bad (self, strlen (self), 4, "same node", &o);
    const char *quote = "[JUNCTIONS]\n\"J1 1\n";
    expect_bad (quote, strlen (quote), 2, "unclosed double quote", &o);
    const char *dup = "[JUNCTIONS]\nJ1 1\nJ2 1\n[CONDUITS]\nC1 J1 J2 3 0.01 0 0\n"
                      "[COORDINATES]\nJ1 5 5\nJ2 6 6\nj1 7 7\n";
    expect_bad (dup, strlen (dup), 9, "node already has coordinates at line 7", &o);

    /* Bad options are refused before the file is read. */
    a = point_area (s_hand_bus, 4);
    o.coord_unit_m = 0;
    assert_int_equal (swmm_import (path, &o, a, &r, err, sizeof err), -1);
    assert_non_null (strstr (err, "coord_unit_m"));
    swmm_report_free (&r);
    swmm_opts_defaults (&o);
    assert_int_equal (swmm_import ("/nonexistent/x.inp", &o, a, NULL, err, sizeof err), -1);
    assert_non_null (strstr (err, "/nonexistent/x.inp: cannot open"));
    assert_null (a->sewer_x);
    area_destroy (&a);
}

static int setup (void **state)
{
    (void) state;
    snprintf (tmpdir, sizeof tmpdir, "/tmp/test_swmm_XXXXXX");
    return mkdtemp (tmpdir) ? 0 : -1;
}

static int teardown (void **state)
{
    (void) state;
    const char *names[] = {"hand.inp", "random.inp", "map.csv", "bad.inp", "unknown.inp", "names.inp",
                           "city.inp"};
    char p[512];
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        unlink (tmp_path (names[i], p, sizeof p));
    rmdir (tmpdir);
    return 0;
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_pump_control),
        cmocka_unit_test (test_handmade),
        cmocka_unit_test (test_synthetic_city),
        cmocka_unit_test (test_nearest_hand),
        cmocka_unit_test (test_nearest_random),
        cmocka_unit_test (test_explicit_table),
        cmocka_unit_test (test_bad_files),
        cmocka_unit_test (test_names_and_lengths),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
