/*
 * test_opendss.c - the OpenDSS importer on the real circuits under
 * $RESIL_DATA_DIR/opendss (IEEE 13, IEEE 123, EPRI J1) and on small
 * hand-written circuits whose answers follow from their construction.
 *
 * Counts in the files are taken by a deliberately naive line scanner
 * (count_defs) that shares no code with the importer: "New Class." at the
 * start of a line, numcust= on it, switch=yes, enabled=false. Bad files
 * must give an error naming file:line and the reason.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "opendss.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

static char err[1024];

static const char *data_dir (void)
{
    const char *d = getenv ("RESIL_DATA_DIR");
    if (!d || !*d)
        fail_msg ("RESIL_DATA_DIR is not set: run the test through ctest");
    return d;
}

static void data_path (char *out, size_t len, const char *rel)
{
    snprintf (out, len, "%s/opendss/%s", data_dir (), rel);
}

/* ---- the independent counter ------------------------------------------ */

typedef struct {
    unsigned defs, switches, disabled;
    unsigned long long numcust;
} counts_t;

/* Counts lines "New <cls>.<name>" (case-insensitive, after white space). */
static counts_t count_defs (const char *rel, const char *cls)
{
    char path[4096];
    data_path (path, sizeof path, rel);
    FILE *f = fopen (path, "r");
    if (!f)
        fail_msg ("cannot open %s", path);
    counts_t c = {0};
    char line[8192];
    size_t cl = strlen (cls);
    while (fgets (line, sizeof line, f)) {
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (strncasecmp (p, "new", 3) != 0 || !(p[3] == ' ' || p[3] == '\t'))
            continue;
        p += 3;
        while (*p == ' ' || *p == '\t')
            p++;
        if (strncasecmp (p, "object=", 7) == 0)
            p += 7;
        if (strncasecmp (p, cls, cl) != 0 || p[cl] != '.')
            continue;
        c.defs++;
        char low[8192];
        size_t i = 0;
        for (; line[i] && line[i] != '!'; i++)
            low[i] = (char) tolower ((unsigned char) line[i]);
        low[i] = '\0';
        char *n = strstr (low, "numcust=");
        c.numcust += n ? strtoull (n + 8, NULL, 10) : 1;
        if (strstr (low, "switch=y") || strstr (low, "switch=t"))
            c.switches++;
        if (strstr (low, "enabled=f") || strstr (low, "enabled=n"))
            c.disabled++;
    }
    fclose (f);
    return c;
}

/* Coordinate rows: non-comment lines with a bus name and two more fields. */
static unsigned count_coords (const char *rel)
{
    char path[4096];
    data_path (path, sizeof path, rel);
    FILE *f = fopen (path, "r");
    if (!f)
        fail_msg ("cannot open %s", path);
    unsigned n = 0;
    char line[1024];
    while (fgets (line, sizeof line, f)) {
        char name[256];
        double x, y;
        if (line[0] == '!' || line[0] == '/')
            continue;
        if (sscanf (line, " %255[^, \t] , %lf , %lf", name, &x, &y) == 3
            || sscanf (line, " %255s %lf %lf", name, &x, &y) == 3)
            n++;
    }
    fclose (f);
    return n;
}

/* ---- checks every import must pass ------------------------------------ */

static void check_area (const area_t *a, const opendss_report_t *r)
{
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    assert_int_equal (a->n_feeders, 1);
    assert_int_equal (a->feeder_root[0], 0);
    assert_int_equal (a->n_edges, a->n_nodes - 1);
    assert_int_equal (a->n_depots, 1);
    assert_true (a->depot_x[0] == a->node_x[0] && a->depot_y[0] == a->node_y[0]);
    assert_int_equal (r->nodes, a->n_nodes);
    unsigned kinds = 0;
    for (int k = 0; k < KIND_COUNT; k++)
        kinds += r->edges_by_kind[k];
    assert_int_equal (kinds, a->n_edges);
    assert_int_equal (r->edges_overhead + r->edges_underground, a->n_edges);
    for (uint32_t e = 0; e < a->n_edges; e++) {
        /* Breadth-first order: edge e ends at node e + 1. */
        assert_int_equal (a->edge_to[e], e + 1);
        assert_true (a->edge_from[e] < a->edge_to[e]);
        const double *b = a->patch_box + 4 * (size_t) a->edge_patch[e];
        double mx = 0.5 * (a->node_x[a->edge_from[e]] + a->node_x[a->edge_to[e]]);
        double my = 0.5 * (a->node_y[a->edge_from[e]] + a->node_y[a->edge_to[e]]);
        assert_true (mx >= b[0] && mx <= b[2] && my >= b[1] && my <= b[3]);
        assert_true (fabs ((b[2] - b[0]) - 3000.0) < 1e-6 && fabs ((b[3] - b[1]) - 3000.0) < 1e-6);
        assert_true (a->edge_veg[e] == (a->edge_overhead[e] ? 0.5f : 0.0f));
    }
    /* The grid covers every node with at least the 1 km margin. */
    double gx0 = INFINITY, gy0 = INFINITY, gx1 = -INFINITY, gy1 = -INFINITY;
    for (uint32_t p = 0; p < a->n_patches; p++) {
        gx0 = fmin (gx0, a->patch_box[4 * p]);
        gy0 = fmin (gy0, a->patch_box[4 * p + 1]);
        gx1 = fmax (gx1, a->patch_box[4 * p + 2]);
        gy1 = fmax (gy1, a->patch_box[4 * p + 3]);
    }
    for (uint32_t n = 0; n < a->n_nodes; n++)
        assert_true (a->node_x[n] - gx0 >= 1000.0 - 1e-6 && gx1 - a->node_x[n] >= 1000.0 - 1e-6
                     && a->node_y[n] - gy0 >= 1000.0 - 1e-6 && gy1 - a->node_y[n] >= 1000.0 - 1e-6);
    for (uint32_t c = 0; c < a->n_customers; c++) {
        assert_true (a->cust_x[c] == a->node_x[a->cust_node[c]]);
        assert_true (a->cust_y[c] == a->node_y[a->cust_node[c]]);
    }
    assert_int_equal (area_total_customers (a), r->customer_count);
}

static int64_t edge_of (const opendss_names_t *nm, const char *name)
{
    for (uint32_t e = 0; e < nm->n_edges; e++)
        if (strcmp (nm->edge_name[e], name) == 0)
            return e;
    return -1;
}

/* ---- IEEE 13 ----------------------------------------------------------- */

static void test_ieee13 (void **state)
{
    (void) state;
    char master[4096];
    data_path (master, sizeof master, "ieee/13Bus/IEEE13Nodeckt.dss");
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    area_t *a = opendss_import_names (master, &o, &r, &nm, err, sizeof err);
    if (!a)
        fail_msg ("%s", err);
    check_area (a, &r);
    counts_t lines = count_defs ("ieee/13Bus/IEEE13Nodeckt.dss", "line");
    counts_t loads = count_defs ("ieee/13Bus/IEEE13Nodeckt.dss", "load");
    counts_t xf = count_defs ("ieee/13Bus/IEEE13Nodeckt.dss", "transformer");
    assert_int_equal (lines.defs, 12);
    assert_int_equal (r.lines, lines.defs - lines.switches);
    assert_int_equal (r.switches, lines.switches);
    assert_int_equal (r.transformers, xf.defs);
    assert_int_equal (r.loads, loads.defs);
    assert_int_equal (r.customer_count, loads.numcust);
    assert_int_equal (r.coord_rows, count_coords ("ieee/13Bus/IEEE13Node_BusXY.csv"));
    /* Every bus has coordinates; the three single-phase regulators between
     * 650 and RG60 form one component (2 merged). */
    assert_int_equal (a->n_nodes, 16);
    assert_int_equal (r.parallel_merged, 2);
    assert_int_equal (r.opened_loops, 0);
    assert_int_equal (r.buses_placed, 0);
    assert_string_equal (nm->node_name[0], "sourcebus");
    /* Configurations 606 (concentric neutral) and 607 (tape shield) are the
     * feeder's two cables; everything else is overhead. */
    assert_int_equal (r.edges_underground, 2);
    assert_int_equal (a->edge_overhead[edge_of (nm, "line.692675")], 0);
    assert_int_equal (a->edge_overhead[edge_of (nm, "line.684652")], 0);
    /* XFM1 steps down to 480 V: the only secondary. */
    assert_int_equal (r.edges_by_kind[KIND_SECONDARY], 1);
    assert_int_equal (a->edge_kind[edge_of (nm, "transformer.xfm1")], KIND_SECONDARY);
    /* 2000 ft; 1-phase line 684-611 is a lateral, 3-phase 632-671 primary. */
    assert_true (fabs (a->edge_length[edge_of (nm, "line.650632")] - 609.6) < 1e-9);
    assert_int_equal (a->edge_kind[edge_of (nm, "line.684611")], KIND_LATERAL);
    assert_int_equal (a->edge_kind[edge_of (nm, "line.670671")], KIND_PRIMARY);
    /* Schematic coordinates 1:1 (bus 632 at 200, 250). */
    int64_t n632 = opendss_names_find_bus (nm, "632.1.2.3");
    assert_true (n632 > 0);
    assert_true (a->node_x[n632] == 200.0 && a->node_y[n632] == 250.0);
    opendss_names_destroy (&nm);
    area_destroy (&a);

    /* The caller's own Buscoords file is read after the scripts and wins,
     * and coordinates are scaled by coord_unit_m. */
    char tmpl[] = "/tmp/test_opendss_XXXXXX";
    assert_non_null (mkdtemp (tmpl));
    char coords[4200];
    snprintf (coords, sizeof coords, "%s/xy.csv", tmpl);
    FILE *f = fopen (coords, "w");
    assert_non_null (f);
    fprintf (f, "Bus,X,Y\n632, 10, 20\n");
    fclose (f);
    o.buscoords = coords;
    o.coord_unit_m = 2.0;
    a = opendss_import_names (master, &o, &r, &nm, err, sizeof err);
    if (!a)
        fail_msg ("%s", err);
    n632 = opendss_names_find_bus (nm, "632");
    assert_true (a->node_x[n632] == 20.0 && a->node_y[n632] == 40.0);
    int64_t n650 = opendss_names_find_bus (nm, "650");
    assert_true (a->node_x[n650] == 400.0 && a->node_y[n650] == 700.0);
    assert_int_equal (r.coord_rows, 17);
    opendss_names_destroy (&nm);
    area_destroy (&a);
    unlink (coords);
    rmdir (tmpl);
}

/* ---- IEEE 123 ---------------------------------------------------------- */

static void test_ieee123 (void **state)
{
    (void) state;
    char master[4096], coords[4096];
    data_path (master, sizeof master, "ieee/123Bus/IEEE123Master.dss");
    data_path (coords, sizeof coords, "ieee/123Bus/BusCoords.dat");
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    o.buscoords = coords;
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    area_t *a = opendss_import_names (master, &o, &r, &nm, err, sizeof err);
    if (!a)
        fail_msg ("%s", err);
    check_area (a, &r);
    counts_t lines = count_defs ("ieee/123Bus/IEEE123Master.dss", "line");
    counts_t xf1 = count_defs ("ieee/123Bus/IEEE123Master.dss", "transformer");
    counts_t xf2 = count_defs ("ieee/123Bus/IEEE123Regulators.DSS", "transformer");
    counts_t loads = count_defs ("ieee/123Bus/IEEE123Loads.DSS", "load");
    assert_int_equal (lines.defs, 126);
    assert_int_equal (loads.defs, 91);
    assert_int_equal (r.lines + r.switches, lines.defs);
    assert_int_equal (r.switches, lines.switches);
    assert_int_equal (r.transformers, xf1.defs + xf2.defs);
    assert_int_equal (r.loads, loads.defs);
    assert_int_equal (r.customer_count, loads.numcust);
    assert_int_equal (r.coord_rows, count_coords ("ieee/123Bus/BusCoords.dat"));
    /* The normally-open points Sw7 and Sw8 lead to the coordinate-less
     * buses 300_OPEN and 94_OPEN: they take their switch's coordinates. */
    assert_int_equal (r.buses_placed, 2);
    int64_t op = opendss_names_find_bus (nm, "300_OPEN");
    int64_t n151 = opendss_names_find_bus (nm, "151");
    assert_true (op > 0 && n151 > 0);
    assert_true (a->node_x[op] == a->node_x[n151] && a->node_y[op] == a->node_y[n151]);
    assert_int_equal (r.unreachable_buses, 0);
    /* Regulator banks 25-25r (2 phases) and 160-160r (3 phases): 3 merged. */
    assert_int_equal (r.parallel_merged, 3);
    /* 0.4 kft for L115. */
    assert_true (fabs (a->edge_length[edge_of (nm, "line.l115")] - 121.92) < 1e-9);
    /* Line code 12 is the feeder's concentric-neutral cable (L61-L65). */
    for (int i = 61; i <= 65; i++) {
        char name[32];
        snprintf (name, sizeof name, "line.l%d", i);
        assert_int_equal (a->edge_overhead[edge_of (nm, name)], 0);
    }
    assert_int_equal (a->edge_overhead[edge_of (nm, "line.l1")], 1);
    opendss_names_destroy (&nm);
    area_destroy (&a);

    /* The same circuit through a wrapper using Compile (file) and a quoted
     * Windows-style path to the coordinates. */
    char tmpl[] = "/tmp/test_opendss_XXXXXX";
    assert_non_null (mkdtemp (tmpl));
    char wrap[4200];
    snprintf (wrap, sizeof wrap, "%s/run.dss", tmpl);
    FILE *f = fopen (wrap, "w");
    assert_non_null (f);
    char win[4096];
    snprintf (win, sizeof win, "%s", coords);
    for (char *p = win; *p; p++)
        if (*p == '/')
            *p = '\\';
    fprintf (f, "Compile (%s)\nSolve\nBusCoords \"%s\"  ! load in bus coordinates\n", master, win);
    fclose (f);
    /* The wrapper reads files outside its own tree: allowed explicitly. */
    opendss_opts_t wo;
    opendss_opts_defaults (&wo);
    wo.allow_outside = 1;
    opendss_report_t r2;
    a = opendss_import (wrap, &wo, &r2, err, sizeof err);
    if (!a)
        fail_msg ("%s", err);
    assert_int_equal (r2.nodes, r.nodes);
    assert_int_equal (r2.customer_count, r.customer_count);
    area_destroy (&a);
    unlink (wrap);
    rmdir (tmpl);
}

/* ---- EPRI J1 ----------------------------------------------------------- */

static void test_epri_j1 (void **state)
{
    (void) state;
    char master[4096];
    data_path (master, sizeof master, "epri-j1/Master_noPV.dss");
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    o.coord_unit_m = 0.3048006096; /* US survey feet */
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    area_t *a = opendss_import_names (master, &o, &r, &nm, err, sizeof err);
    if (!a)
        fail_msg ("%s", err);
    check_area (a, &r);

    static const char *files[] = {"Substation.dss", "Lines.dss", "Transformers.dss",
                                  "LoadsInd.dss", "Services.dss", "Capacitors.dss",
                                  "Regulators.dss"};
    counts_t line = {0}, xf = {0}, load = {0};
    unsigned disabled = 0;
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char rel[256];
        snprintf (rel, sizeof rel, "epri-j1/%s", files[i]);
        counts_t c = count_defs (rel, "line");
        line.defs += c.defs;
        line.switches += c.switches;
        disabled += c.disabled;
        c = count_defs (rel, "transformer");
        xf.defs += c.defs;
        disabled += c.disabled;
        c = count_defs (rel, "load");
        load.defs += c.defs;
        load.numcust += c.numcust;
        disabled += c.disabled;
    }
    counts_t primary = count_defs ("epri-j1/Lines.dss", "line");
    counts_t services = count_defs ("epri-j1/Services.dss", "line");
    counts_t custloads = count_defs ("epri-j1/LoadsInd.dss", "load");
    counts_t dist = count_defs ("epri-j1/Transformers.dss", "transformer");
    /* The figures tests/data/README.md states. */
    assert_int_equal (primary.defs, 1225);
    assert_int_equal (services.defs, 1385);
    assert_int_equal (custloads.defs, 1384);
    assert_int_equal (r.lines + r.switches + primary.disabled, line.defs);
    assert_int_equal (r.switches, line.switches);
    assert_int_equal (r.disabled, disabled);
    assert_int_equal (r.transformers, xf.defs);
    assert_int_equal (r.loads, load.defs);
    assert_int_equal (r.customer_count, load.numcust);
    assert_int_equal (r.customers_defined, load.numcust);
    assert_int_equal (r.coord_rows, count_coords ("epri-j1/Buscoords.dss"));
    assert_int_equal (r.coord_rows, 3440);
    assert_int_equal (r.unreachable_buses, 0);
    assert_int_equal (r.dropped_loads, 0);
    assert_int_equal (r.opened_loops, 0);
    /* Every drop in Services.dss is a service; every distribution
     * transformer (to 240 V) a secondary; the enabled lines of Lines.dss are
     * all primary or lateral, with the regulators and substation
     * transformer besides. */
    assert_int_equal (r.edges_by_kind[KIND_SERVICE], services.defs);
    assert_int_equal (r.edges_by_kind[KIND_SECONDARY], dist.defs);
    assert_true (r.edges_by_kind[KIND_PRIMARY] + r.edges_by_kind[KIND_LATERAL]
                 >= primary.defs - primary.disabled);
    /* Coordinates in metres from state-plane feet; source bus S at the root. */
    assert_string_equal (nm->node_name[0], "s");
    int64_t b = opendss_names_find_bus (nm, "B4988");
    assert_true (b > 0);
    assert_true (fabs (a->node_x[b] - 1590568 * 0.3048006096) < 1e-6);
    assert_true (fabs (a->node_y[b] - 14276329 * 0.3048006096) < 1e-6);
    /* Lengths: 88.696797 m as given; a drop of 0.1 kft is 30.48 m. */
    assert_true (fabs (a->edge_length[edge_of (nm, "line.oh_b13552")] - 88.696797) < 1e-9);
    assert_true (fabs (a->edge_length[edge_of (nm, "line.b13552-1-a_cust4")] - 30.48) < 1e-9);
    /* UG- line codes are underground, OH- overhead. */
    assert_int_equal (a->edge_overhead[edge_of (nm, "line.oh_b13552")], 1);
    int ug_lines = 0;
    for (uint32_t e = 0; e < nm->n_edges; e++)
        if (strncmp (nm->edge_name[e], "line.ug_", 8) == 0) {
            assert_int_equal (a->edge_overhead[e], 0);
            ug_lines++;
        }
    assert_true (ug_lines > 0);

    /* Same files, same area, byte for byte. */
    opendss_report_t r2;
    area_t *a2 = opendss_import (master, &o, &r2, err, sizeof err);
    assert_non_null (a2);
    assert_int_equal (a2->n_nodes, a->n_nodes);
    assert_memory_equal (a2->node_x, a->node_x, a->n_nodes * sizeof (double));
    assert_memory_equal (a2->edge_from, a->edge_from, a->n_edges * sizeof (uint32_t));
    assert_memory_equal (a2->edge_length, a->edge_length, a->n_edges * sizeof (double));
    assert_memory_equal (a2->edge_kind, a->edge_kind, a->n_edges);
    area_destroy (&a2);
    opendss_names_destroy (&nm);
    area_destroy (&a);
}

/* ---- hand-written circuits -------------------------------------------- */

typedef struct {
    char dir[64];
} tmpdir_t;

static void tmp_open (tmpdir_t *t)
{
    snprintf (t->dir, sizeof t->dir, "/tmp/test_opendss_XXXXXX");
    assert_non_null (mkdtemp (t->dir));
}

static void tmp_write (const tmpdir_t *t, const char *name, const char *text)
{
    char path[256];
    snprintf (path, sizeof path, "%s/%s", t->dir, name);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fputs (text, f);
    fclose (f);
}

static void tmp_close (tmpdir_t *t)
{
    char cmd[128];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", t->dir);
    assert_int_equal (system (cmd), 0);
}

static area_t *tmp_import (const tmpdir_t *t, opendss_report_t *r, opendss_names_t **nm)
{
    char path[256];
    snprintf (path, sizeof path, "%s/Master.dss", t->dir);
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    return opendss_import_names (path, &o, r, nm, err, sizeof err);
}

/* Fails unless the import fails with every fragment in its message. */
static void expect_error (const tmpdir_t *t, const char *frag1, const char *frag2)
{
    opendss_report_t r;
    area_t *a = tmp_import (t, &r, NULL);
    if (a) {
        area_destroy (&a);
        fail_msg ("import succeeded; expected an error with '%s'", frag1);
    }
    if (!strstr (err, frag1) || (frag2 && !strstr (err, frag2)))
        fail_msg ("error '%s' lacks '%s' / '%s'", err, frag1, frag2 ? frag2 : "");
}

static const char *s_coords =
    "Bus,X,Y\n"
    "src, 0, 0\nb1, 100, 0\nb2, 200, 0\nb3, 100, 100\nlv1, 100, 110\nlv2, 100, 130\n"
    "lv3, 100, 150\nc1, 90, 110\n";

static void test_features (void **state)
{
    (void) state;
    tmpdir_t t;
    tmp_open (&t);
    tmp_write (&t, "xy.csv", s_coords);
    tmp_write (&t, "codes.dss",
               "/* line codes; this block comment\n"
               "   spans lines */\n"
               "New Linecode.UGX units=kft c1=100    ! underground by its name\n"
               "new linecode.plain nphases=1 units=mi\n");
    tmp_write (&t, "Master.dss",
               "clear\n"
               "NEW CIRCUIT.Test bus1=src basekv=12.47\n"
               "Redirect codes.dss\n"
               "New Line.A src.1.2.3 b1 plain 0.5        // positional: 0.5 mi\n"
               "New Line.B bus1=b1.1.2.3 bus2=b2\n"
               "~ length=2 units=km\n"
               "more linecode=UGX\n"
               "New Line.C like=B bus1=b2 bus2=b3 length=100 units=ft\n"
               "New Transformer.T1 phases=1 windings=2 buses=[b3 lv1] kvs=[7.2 0.24]\n"
               "New Line.Svc1 bus1=lv1 bus2=c1 length=30 units=m\n"
               "New Line.Sec bus1=lv1 bus2=lv2 length=20 units=m\n"
               "New Line.Drop bus1=lv2 bus2=lv3 length=20 units=m\n"
               "New Load.L1 bus1=c1 numcust=3\n"
               "New Load.L2 bus=lv3.1\n"
               "New Line.Tie bus1=b1 bus2=b3 switch=yes\n"
               "New Line.Dis bus1=src bus2=zz enabled=no\n"
               "New Capacitor.C1 bus1=b2 kvar=300\n"
               "Frobnicate now\n"
               "Set voltagebases=[12.47, 0.24]\n"
               "Calcv\n"
               "Buscoords xy.csv\n");
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    area_t *a = tmp_import (&t, &r, &nm);
    if (!a)
        fail_msg ("%s", err);
    check_area (a, &r);
    /* src b1 b2 b3 lv1 lv2 lv3 c1; the tie switch closes b1-b2-b3-b1 and is
     * the component opened. */
    assert_int_equal (a->n_nodes, 8);
    assert_int_equal (r.opened_loops, 1);
    assert_int_equal (edge_of (nm, "line.tie"), -1);
    assert_int_equal (r.disabled, 1);
    assert_int_equal (r.ignored_elements, 1);
    assert_int_equal (r.ignored_commands, 1);
    assert_true (r.n_warnings >= 2);
    int64_t ea = edge_of (nm, "line.a"), eb = edge_of (nm, "line.b"), ec = edge_of (nm, "line.c");
    assert_true (ea >= 0 && eb >= 0 && ec >= 0);
    assert_true (fabs (a->edge_length[ea] - 0.5 * 1609.3) < 1e-9); /* OpenDSS's mile */
    assert_true (fabs (a->edge_length[eb] - 2000.0) < 1e-9);
    assert_true (fabs (a->edge_length[ec] - 30.48) < 1e-9);
    /* A: one phase from its line code -> lateral; B, C: three -> primary,
     * underground (UGX, copied to C by like=). */
    assert_int_equal (a->edge_kind[ea], KIND_LATERAL);
    assert_int_equal (a->edge_kind[eb], KIND_PRIMARY);
    assert_int_equal (a->edge_overhead[ea], 1);
    assert_int_equal (a->edge_overhead[eb], 0);
    assert_int_equal (a->edge_overhead[ec], 0);
    /* T1 to 240 V: secondary, underground like the cable feeding it, length
     * from coordinates (10 m). */
    int64_t et = edge_of (nm, "transformer.t1");
    assert_int_equal (a->edge_kind[et], KIND_SECONDARY);
    assert_int_equal (a->edge_overhead[et], 0);
    assert_true (fabs (a->edge_length[et] - 10.0) < 1e-9);
    /* Svc1 is a service by name; Sec feeds another LV line, so secondary;
     * Drop ends at a load bus with nothing after it, so service. */
    assert_int_equal (a->edge_kind[edge_of (nm, "line.svc1")], KIND_SERVICE);
    assert_int_equal (a->edge_kind[edge_of (nm, "line.sec")], KIND_SECONDARY);
    assert_int_equal (a->edge_kind[edge_of (nm, "line.drop")], KIND_SERVICE);
    /* Customers: 3 at c1, 1 at lv3. */
    assert_int_equal (a->n_customers, 2);
    assert_int_equal (area_total_customers (a), 4);
    assert_string_equal (nm->cust_name[0], "load.l1");
    assert_int_equal (a->cust_count[0], 3);
    assert_int_equal (a->cust_node[1], opendss_names_find_bus (nm, "LV3"));
    assert_string_equal (a->name, "Test");
    opendss_names_destroy (&nm);
    area_destroy (&a);

    /* Open commands and SwtControl open points: the far side is dropped with
     * its loads, reported, not silent. */
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "New Line.A bus1=src bus2=b1 length=1\n"
               "New Line.B bus1=b1 bus2=b2 length=1\n"
               "New Line.C bus1=b1 bus2=b3 length=1\n"
               "New Load.L2 bus1=b2 numcust=5\n"
               "New Load.L3 bus1=b3 numcust=7\n"
               "Open Line.B 1\n"
               "New SwtControl.S1 SwitchedObj=Line.C normal=open\n"
               "Buscoords xy.csv\n");
    /* All the customers lost: refused, naming the buses and the switch. */
    expect_error (&t, "2 of 2 loads (12 of 12 customers, 100.0 %) are on buses not connected",
                  "first such buses: 'b2', 'b3'; New Line.B");
    assert_non_null (strstr (err, "Master.dss:3) is open"));
    {
        char path[256];
        snprintf (path, sizeof path, "%s/Master.dss", t.dir);
        opendss_opts_t o;
        opendss_opts_defaults (&o);
        o.max_unreachable = 1.0;
        a = opendss_import_names (path, &o, &r, NULL, err, sizeof err);
    }
    if (!a)
        fail_msg ("%s", err);
    check_area (a, &r);
    assert_int_equal (a->n_nodes, 2);
    assert_int_equal (r.open_points, 2);
    assert_int_equal (r.unreachable_buses, 2);
    assert_int_equal (r.dropped_loads, 2);
    assert_int_equal (r.dropped_customers, 12);
    assert_int_equal (r.customer_count, 0);
    assert_true (r.n_warnings >= 1);
    area_destroy (&a);

    /* A ring through the source imports radial with one loop opened. */
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "New Line.A bus1=src bus2=b1 length=1\n"
               "New Line.B bus1=b1 bus2=b2 length=1\n"
               "New Line.C bus1=b2 bus2=src length=1\n"
               "Buscoords xy.csv\n");
    a = tmp_import (&t, &r, NULL);
    if (!a)
        fail_msg ("%s", err);
    check_area (a, &r);
    assert_int_equal (a->n_nodes, 3);
    assert_int_equal (r.opened_loops, 1);
    area_destroy (&a);
    tmp_close (&t);
}

static void test_bad_files (void **state)
{
    (void) state;
    tmpdir_t t;
    tmp_open (&t);
    tmp_write (&t, "xy.csv", s_coords);

    /* A quote left open runs to the end of its line, as in OpenDSS: here
     * it swallows bus2. */
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "! a comment\n"
               "New Line.A bus1=\"src bus2=b1 length=1\n");
    expect_error (&t, "Master.dss:3: New Line.A:", "bus2 is not given");

    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "New Foo.X bus1=src\n");
    expect_error (&t, "Master.dss:2:", "unknown class 'Foo'");

    tmp_write (&t, "Lines.dss",
               "New Line.L1 bus1=src bus2=b1 length=1\n"
               "New Line.L2 bus1=b1 bus2=x1 length=1\n");
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "Redirect Lines.dss\n"
               "Buscoords xy.csv\n");
    {
        /* Refused only under --require-coords; else placed (test_rules). */
        char path[256];
        snprintf (path, sizeof path, "%s/Master.dss", t.dir);
        opendss_opts_t o;
        opendss_opts_defaults (&o);
        o.require_coords = 1;
        opendss_report_t r;
        assert_null (opendss_import_names (path, &o, &r, NULL, err, sizeof err));
        if (!strstr (err, "Lines.dss:2: New Line.L2: bus 'x1' has no coordinates"))
            fail_msg ("%s", err);
    }

    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "New Line.L1 bus1=src bus2=b1 length=1\n"
               "New Load.Far bus1=x9 numcust=2\n"
               "Buscoords xy.csv\n");
    expect_error (&t, "1 of 1 loads (2 of 2 customers, 100.0 %) are on buses not connected",
                  "first such buses: 'x9'");

    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "Redirect NoSuchFile.dss\n");
    expect_error (&t, "Master.dss:2:", "'NoSuchFile.dss' does not exist");

    /* Lines that only form a loop away from the source: nothing to feed. */
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "New Line.A bus1=b1 bus2=b2 length=1\n"
               "New Line.B bus1=b2 bus2=b3 length=1\n"
               "New Line.C bus1=b3 bus2=b1 length=1\n"
               "Buscoords xy.csv\n");
    expect_error (&t, "Master.dss:1: New Circuit.T:", "connected to no power-delivery element");

    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\n#%$ garbage\n");
    expect_error (&t, "Master.dss:2:", "not an OpenDSS command");

    /* Counts beyond an int, or NaN from in-line RPN math (0 0 /), are
     * refused, not converted (libFuzzer found phases=1.5e18 converted to
     * int: undefined behaviour). */
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\nNew Transformer.X phases=1555555555555555555\n");
    expect_error (&t, "Master.dss:2: New Transformer.X:", "phases=1555555555555555555 is out of range");
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nNew Linecode.C nphases=(0 0 /)\n");
    expect_error (&t, "Master.dss:2: New Linecode.C:", "nphases='0 0 /' is not a number");
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nNew Line.L bus1=src phases=(0 0 /)\n");
    expect_error (&t, "Master.dss:2: New Line.L:", "phases='0 0 /' is not a number");
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nNew Transformer.X windings=(0 0 /)\n");
    expect_error (&t, "Master.dss:2:", "windings='0 0 /' is not a number");

    /* Files outside the model's tree (its folder's parent) are refused unread (issue 10): a
     * device that never ends, a system file whose first line must not be
     * echoed, a coordinate file reached through "..". */
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nRedirect /dev/zero\n");
    expect_error (&t, "Master.dss:2:", "lies outside the model's folder");
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nRedirect /etc/passwd\n");
    expect_error (&t, "Master.dss:2:", "/etc/passwd lies outside the model's folder");
    assert_null (strstr (err, "root:"));
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nBuscoords ../../etc/hostname\n");
    expect_error (&t, "Master.dss:2: buscoords:", "lies outside the model's folder");
    /* Allowed outside, a device is still no file to read. */
    {
        char path[256];
        snprintf (path, sizeof path, "%s/Master.dss", t.dir);
        tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nRedirect /dev/zero\n");
        opendss_opts_t o;
        opendss_opts_defaults (&o);
        o.allow_outside = 1;
        opendss_report_t r;
        assert_null (opendss_import_names (path, &o, &r, NULL, err, sizeof err));
        assert_non_null (strstr (err, "not a regular file"));
    }

    tmp_write (&t, "loop.dss", "! includes itself\nRedirect LOOP.DSS\n");
    tmp_write (&t, "Master.dss", "New Circuit.T bus1=src\nRedirect loop.dss\n");
    expect_error (&t, "loop.dss:2:", "nest deeper");

    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\n"
               "New Line.A bus1=src bus2=b1 length=abc\n");
    expect_error (&t, "Master.dss:2: New Line.A:", "length='abc' is not a number");


    tmp_write (&t, "Master.dss", "New Line.A bus1=src bus2=b1 length=1\nBuscoords xy.csv\n");
    expect_error (&t, "no 'New Circuit'", NULL);

    tmp_write (&t, "bad.csv", "src, 0, 0\nb1, 1\n");
    tmp_write (&t, "Master.dss",
               "New Circuit.T bus1=src\nNew Line.A bus1=src bus2=b1\nBuscoords bad.csv\n");
    expect_error (&t, "bad.csv:2:", "expected 'bus, x, y'");

    /* A binary file is refused, not crashed on. */
    tmp_write (&t, "Master.dss", "\x7f\x45\x4c\x46\x02\x01\x01(((\n");
    expect_error (&t, "Master.dss:1:", NULL);

    char missing[256];
    snprintf (missing, sizeof missing, "%s/none.dss", t.dir);
    assert_null (opendss_import (missing, NULL, NULL, err, sizeof err));
    assert_non_null (strstr (err, "none.dss"));
    tmp_close (&t);
}


/* ---- the OpenDSS language and network rules (docs/import-opendss.md) ---- */

/* Checks every import must pass, whatever its feeders: a valid forest
 * whose feeders are contiguous node ranges, root first, edges in node
 * order, customers at their nodes. */
static void check_forest (const area_t *a, const opendss_report_t *r)
{
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    assert_int_equal (r->nodes, a->n_nodes);
    assert_int_equal (a->n_edges, a->n_nodes - a->n_feeders);
    for (uint32_t e = 0; e < a->n_edges; e++) {
        assert_true (a->edge_from[e] < a->edge_to[e]);
        if (e > 0)
            assert_true (a->edge_to[e] > a->edge_to[e - 1]);
    }
    for (uint32_t f = 0; f + 1 < a->n_feeders; f++)
        assert_true (a->feeder_root[f] < a->feeder_root[f + 1]);
    for (uint32_t c = 0; c < a->n_customers; c++)
        assert_true (a->cust_x[c] == a->node_x[a->cust_node[c]]);
    assert_int_equal (area_total_customers (a), r->customer_count);
    assert_int_equal (r->imported_customers, r->customer_count);
}

static area_t *tmp_import_opts (const tmpdir_t *t, const opendss_opts_t *o, opendss_report_t *r,
                                opendss_names_t **nm)
{
    char path[256];
    snprintf (path, sizeof path, "%s/Master.dss", t->dir);
    area_t *a = opendss_import_names (path, o, r, nm, err, sizeof err);
    if (!a)
        fail_msg ("%s", err);
    check_forest (a, r);
    return a;
}

static uint32_t node_of (const opendss_names_t *nm, const char *bus)
{
    int64_t n = opendss_names_find_bus (nm, bus);
    if (n < 0)
        fail_msg ("no node for bus %s", bus);
    return (uint32_t) n;
}

/* Parsing as OpenDSS's ParserDel and executive do. */
static void test_language (void **state)
{
    (void) state;
    tmpdir_t t;
    tmp_open (&t);
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    assert_int_equal (mkdir (strcat (strcpy ((char[128]){0}, t.dir), "/sub"), 0777), 0);
    tmp_write (&t, "sub/xy.csv", "\"src\" 0 0\nb1 100,0\nb2, 200, 0\nb3 , 300 , 0\n"
                                 "b4 400 0\nb5 500 0\nl(r:x-y) 600 0\n");
    tmp_write (&t, "sub/net.dss",
               "New Circuit.T bus1=src basekv=12.47\n"
               /* names with parentheses and colons are one token; RPN in any
                * quote; "//" ends a token anywhere */
               "New Line.A bus1=src bus2=b1 length=[0.5 2 *] units=km// a comment\n"
               "New Line.B bus1=b1 bus2=b2 length=\"100 2 /\" units=metres\n"
               "/* a block comment opens in column 1 only\n"
               "New Line.Z bus1=b1 bus2=zz */\n"
               "New Line.C b2 b3 length=(2 pi *) units=m\n"
               /* a second New edits; positional values restart on ~ lines */
               "New Line.D bus1=b3\n"
               "New Line.D length=1 units=kft\n"
               "~ b3 b4\n"
               /* abbreviations in OpenDSS's order, bare and Name.prop forms */
               "New Line.E b4 b5 length=1\n"
               "e=no\n"
               "Line.E.en=yes\n"
               "E.length=3\n"
               "New Line.l(r:x-y) bus1=b5 bus2=l(r:x-y) length=1 units=mm\n"
               /* an empty value ends the command: units=ft is not read */
               "New Line.F bus1=b5 bus2=b6 length=4 ,, units=ft\n"
               "Open Line.F 1 2\n"
               "redir more.dss\n"
               /* Compile leaves the current folder at sub/, Buscoords reads sub/xy.csv */
               "Buscoords xy.csv\n");
    tmp_write (&t, "sub/more.dss", "New Load.L1 bus=b6 numcust=2\nNew Load.L2 1 b5 0.24 1 numcust=3\n");
    tmp_write (&t, "Master.dss", "Compile sub/net\n");
    area_t *a = tmp_import_opts (&t, &o, &r, &nm);
    assert_int_equal (edge_of (nm, "line.z"), -1);
    assert_true (fabs (a->edge_length[edge_of (nm, "line.a")] - 1000.0) < 1e-9);
    assert_true (fabs (a->edge_length[edge_of (nm, "line.b")] - 50.0) < 1e-9);
    assert_true (fabs (a->edge_length[edge_of (nm, "line.c")] - 2.0 * M_PI) < 1e-9);
    int64_t ed = edge_of (nm, "line.d");
    assert_true (ed >= 0 && fabs (a->edge_length[ed] - 304.8) < 1e-9);
    assert_int_equal (a->edge_from[ed], node_of (nm, "b3"));
    assert_int_equal (a->edge_to[ed], node_of (nm, "b4"));
    int64_t ee = edge_of (nm, "line.e");
    assert_true (ee >= 0 && fabs (a->edge_length[ee] - 3.0) < 1e-9);
    assert_true (fabs (a->edge_length[edge_of (nm, "line.l(r:x-y)")] - 0.001) < 1e-12);
    /* F: one conductor opened, still connected; its length in the default unit (m). */
    int64_t ef = edge_of (nm, "line.f");
    assert_true (ef >= 0 && fabs (a->edge_length[ef] - 4.0) < 1e-9);
    assert_int_equal (a->n_customers, 2);
    assert_int_equal (area_total_customers (a), 5);
    /* b6 has no coordinates: placed at b5, which it hangs off. */
    assert_int_equal (r.buses_placed, 1);
    uint32_t b5 = node_of (nm, "b5"), b6 = node_of (nm, "b6");
    assert_true (a->node_x[b6] == a->node_x[b5] && a->node_y[b6] == a->node_y[b5]);
    opendss_names_destroy (&nm);
    area_destroy (&a);
    tmp_close (&t);
}

/* What connects, what opens, how buses are placed, what a lost load does,
 * and how a region splits into feeders. */
static void test_network_rules (void **state)
{
    (void) state;
    tmpdir_t t;
    tmp_open (&t);
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    opendss_report_t r;
    opendss_names_t *nm = NULL;
    tmp_write (&t, "xy.csv", "src 0 0\nhv 10 0\nm1 100 0\nm2 400 0\nd 1000 0\nlv 1000 10\n"
                             "ld 1000 50\nx2 2000 0\n");
    /* A source behind a series reactor; a series capacitor; a shunt
     * capacitor joins nothing; an autotransformer; buses m1b (between m1
     * and m2 on the way to d) and far (hanging off d) have no coordinates. */
    tmp_write (&t, "Master.dss",
               "New Circuit.R bus1=src basekv=12.47\n"
               "New Reactor.R1 bus1=src bus2=hv x=0.1\n"
               "New Line.L1 bus1=hv bus2=m1 length=90 units=m\n"
               "New Line.L2 bus1=m1 bus2=m1b length=100 units=m\n"
               "New Line.L3 bus1=m1b bus2=m2 length=200 units=m\n"
               "New Capacitor.CS bus1=m2 bus2=m3 kvar=100\n"
               "New Capacitor.Shunt bus1=m3 kvar=100\n"
               "New AutoTrans.AT buses=[m3 d] kvs=[12.47 12.47]\n"
               "New Transformer.T phases=1 buses=[d lv] kvs=[7.2 0.24]\n"
               "New Line.S bus1=lv bus2=ld length=40 units=m\n"
               "New Line.Far bus1=d bus2=far length=5 units=m\n"
               "New Load.A bus1=ld numcust=10\n"
               "New Load.B bus1=far numcust=5\n"
               "Buscoords xy.csv\n");
    area_t *a = tmp_import_opts (&t, &o, &r, &nm);
    assert_int_equal (a->n_feeders, 1);
    assert_int_equal (r.series_devices, 2);
    assert_int_equal (r.transformers, 2);
    assert_int_equal (r.buses_placed, 3); /* m1b, m3, far */
    assert_int_equal (r.imported_customers, 15);
    /* m1b sits 100/300 of the way from m1 (100) to m2 (400). */
    uint32_t m1b = node_of (nm, "m1b");
    assert_true (fabs (a->node_x[m1b] - 200.0) < 1e-3 && fabs (a->node_y[m1b]) < 1e-9);
    uint32_t far = node_of (nm, "far"), d = node_of (nm, "d");
    assert_true (a->node_x[far] == a->node_x[d] && a->node_y[far] == a->node_y[d]);
    assert_true (edge_of (nm, "reactor.r1") >= 0 && edge_of (nm, "autotrans.at") >= 0);
    opendss_names_destroy (&nm);
    area_destroy (&a);

    /* --require-coords refuses the same circuit, naming the first bus. */
    o.require_coords = 1;
    {
        char path[256];
        snprintf (path, sizeof path, "%s/Master.dss", t.dir);
        assert_null (opendss_import_names (path, &o, &r, NULL, err, sizeof err));
        if (!strstr (err, "New Line.L2: bus 'm1b' has no coordinates"))
            fail_msg ("%s", err);
    }
    o.require_coords = 0;

    /* A disabled switch cutting off 1 of 100 customers is allowed (1 %),
     * 2 of 100 are not; the error names the bus and the element. */
    tmp_write (&t, "Master.dss",
               "New Circuit.U bus1=src basekv=12.47\n"
               "New Line.L1 bus1=src bus2=m1 length=90 units=m\n"
               "New Line.Sw bus1=m1 bus2=x2 switch=y enabled=n\n"
               "New Load.A bus1=m1 numcust=99\n"
               "New Load.B bus1=x2 numcust=1\n"
               "Buscoords xy.csv\n");
    a = tmp_import_opts (&t, &o, &r, &nm);
    assert_int_equal (r.dropped_loads, 1);
    assert_int_equal (r.dropped_customers, 1);
    assert_int_equal (r.imported_loads, 1);
    opendss_names_destroy (&nm);
    area_destroy (&a);
    tmp_write (&t, "Master.dss",
               "New Circuit.U bus1=src basekv=12.47\n"
               "New Line.L1 bus1=src bus2=m1 length=90 units=m\n"
               "New Line.Sw bus1=m1 bus2=x2 switch=y enabled=n\n"
               "New Load.A bus1=m1 numcust=98\n"
               "New Load.B bus1=x2 numcust=2\n"
               "Buscoords xy.csv\n");
    expect_error (&t, "1 of 2 loads (2 of 100 customers, 2.0 %)",
                  "New Line.Sw (");
    assert_non_null (strstr (err, "is disabled (enabled=no, Disable) and would join bus 'x2'"));

    /* A region: a 69 kV source, two substations (69/12.47 kV), the first
     * with two feeder heads, the second with one, a second Vsource with a
     * tie to the first feeder that is opened. */
    tmp_write (&t, "xy.csv", "src 0 0\ns1h 100 0\ns1 110 0\na1 200 100\na2 200 -100\n"
                             "s2h 1000 0\ns2 1010 0\nb1 1100 0\nsrc2 5000 0\nc1 5100 0\n");
    tmp_write (&t, "Master.dss",
               "New Circuit.Reg bus1=src basekv=69\n"
               "New Line.T1 bus1=src bus2=s1h length=0.1 units=km\n"
               "New Line.T2 bus1=s1h bus2=s2h length=0.9 units=km\n"
               "New Transformer.Sub1 buses=[s1h s1] kvs=[69 12.47]\n"
               "New Transformer.Sub2 buses=[s2h s2] kvs=[69 12.47]\n"
               "New Line.FA bus1=s1 bus2=a1 length=100 units=m\n"
               "New Line.FB bus1=s1 bus2=a2 length=100 units=m\n"
               "New Line.FC bus1=s2 bus2=b1 length=100 units=m\n"
               "New Load.SubLoad bus1=s1 numcust=1\n"
               "New Load.A1 bus1=a1 numcust=4\nNew Load.A2 bus1=a2 numcust=5\n"
               "New Load.B1 bus1=b1 numcust=6\n"
               "New Vsource.Two bus1=src2 basekv=12.47\n"
               "New Line.G bus1=src2 bus2=c1 length=100 units=m\n"
               "New Line.Tie bus1=c1 bus2=a1 length=4000 units=m switch=y\n"
               "New Load.C1 bus1=c1 numcust=7\n"
               "Buscoords xy.csv\n");
    a = tmp_import_opts (&t, &o, &r, &nm);
    /* The supply (src, s1h, s2h, s1, s2 with the substation load), three
     * feeders FA, FB, FC with roots of their own at s1 and s2, and the
     * second source's feeder. */
    assert_int_equal (a->n_feeders, 5);
    assert_int_equal (r.sources, 2);
    assert_int_equal (r.substations, 2);
    assert_int_equal (r.opened_loops, 1);
    assert_int_equal (edge_of (nm, "line.tie"), -1);
    assert_int_equal (a->n_nodes, 13);
    assert_int_equal (a->n_depots, 3);
    uint32_t ca1 = node_of (nm, "a1");
    int64_t efa = edge_of (nm, "line.fa"), efb = edge_of (nm, "line.fb");
    uint32_t f_a = a->edge_feeder[efa], f_b = a->edge_feeder[efb];
    assert_true (f_a != f_b && f_a != 0 && f_b != 0);
    assert_int_equal (a->edge_to[efa], ca1);
    uint32_t root_a = a->edge_from[efa];
    assert_int_equal (a->feeder_root[f_a], root_a);
    assert_string_equal (nm->node_name[root_a], "s1");
    assert_true (a->node_x[root_a] == 110.0);
    /* The substation load is the supply's customer. */
    for (uint32_t c = 0; c < a->n_customers; c++)
        if (!strcmp (nm->cust_name[c], "load.subload"))
            assert_int_equal (a->cust_node[c], node_of (nm, "s1"));
    opendss_names_destroy (&nm);
    area_destroy (&a);

    /* Clear keeps the coordinates a run script read before compiling again. */
    tmp_write (&t, "net.dss", "Clear\nNew Circuit.K bus1=src basekv=12.47\n"
                              "New Line.L1 bus1=src bus2=m1 length=90 units=m\n"
                              "New Load.A bus1=m1\n");
    tmp_write (&t, "k.csv", "src 0 0\nm1 100 0\n");
    tmp_write (&t, "Master.dss", "Compile net.dss\nBuscoords k.csv\nCompile net.dss\n");
    a = tmp_import_opts (&t, &o, &r, &nm);
    assert_int_equal (r.buses_placed, 0);
    assert_true (a->node_x[node_of (nm, "m1")] == 100.0);
    opendss_names_destroy (&nm);
    area_destroy (&a);

    /* LatLongCoords rows are bus, latitude, longitude, transformed with PROJ
     * into the area's SRID (UTM 17N), like --coords-srid 4326 for lon/lat rows. */
    tmp_write (&t, "ll.csv", "src, 36.0, -80.0\nm1, 36.001, -80.0\n");
    tmp_write (&t, "lonlat.txt", "src -80.0 36.0\nm1 -80.0 36.001\n");
    tmp_write (&t, "Master.dss", "Compile net.dss\nLatLongCoords ll.csv\n");
    a = tmp_import_opts (&t, &o, &r, &nm);
    uint32_t s0 = node_of (nm, "src"), s1 = node_of (nm, "m1");
    /* 0.001 degree of latitude is about 111 m; 80 W is one degree east of
     * UTM 17N's central meridian, about 90 km at 36 N (k0 = 0.9996). */
    assert_true (fabs (a->node_y[s1] - a->node_y[s0] - 110.9) < 0.5);
    assert_true (fabs (a->node_x[s0] - (500000.0 + 0.9996 * 111320.0 * cos (36.0 * M_PI / 180.0)))
                 < 300.0);
    double y_ll = a->node_y[s1];
    opendss_names_destroy (&nm);
    area_destroy (&a);
    tmp_write (&t, "Master.dss", "Compile net.dss\n");
    {
        char path[256];
        snprintf (path, sizeof path, "%s/lonlat.txt", t.dir);
        o.buscoords = path;
        o.coords_srid = 4326;
        a = tmp_import_opts (&t, &o, &r, &nm);
        assert_true (a->node_y[node_of (nm, "m1")] == y_ll);
        opendss_names_destroy (&nm);
        area_destroy (&a);
        o.buscoords = NULL;
        o.coords_srid = 0;
    }
    tmp_close (&t);
}

/* Every shared model imports with all its loads (the independent oracle,
 * tests/opendss_oracle.py, checks the same counts in test_opendss_oracle). */
static void test_shared_models (void **state)
{
    (void) state;
    static const struct {
        const char *master, *coords;
        uint32_t loads, feeders;
    } models[] = {
        {"ieee/13Bus/IEEE13Nodeckt.dss", NULL, 15, 1},
        {"ieee/34Bus/Run_IEEE34Mod1.dss", NULL, 68, 1},
        {"ieee/37Bus/ieee37.dss", NULL, 30, 1},
        {"ieee/123Bus/Run_IEEE123Bus.DSS", NULL, 91, 1},
        {"epri-j1/Master_noPV.dss", NULL, 1385, 1},
        {"epri-ckt5/Master_ckt5.dss", NULL, 1379, 1},
        {"epri-ckt7/Master_ckt7.dss", NULL, 906, 4},
        {"smart-ds-gso-udt14717/Master.dss", NULL, 1825, 1},
    };
    for (size_t i = 0; i < sizeof models / sizeof models[0]; i++) {
        char path[4096];
        data_path (path, sizeof path, models[i].master);
        opendss_opts_t o;
        opendss_opts_defaults (&o);
        opendss_report_t r;
        area_t *a = opendss_import_names (path, &o, &r, NULL, err, sizeof err);
        if (!a)
            fail_msg ("%s: %s", models[i].master, err);
        check_forest (a, &r);
        if (r.loads != models[i].loads || r.imported_loads != r.loads || r.dropped_loads
            || a->n_feeders != models[i].feeders)
            fail_msg ("%s: %u loads defined, %u imported, %u dropped, %u feeders",
                      models[i].master, r.loads, r.imported_loads, r.dropped_loads,
                      a->n_feeders);
        area_destroy (&a);
    }
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_ieee13),
        cmocka_unit_test (test_ieee123),
        cmocka_unit_test (test_epri_j1),
        cmocka_unit_test (test_features),
        cmocka_unit_test (test_bad_files),
        cmocka_unit_test (test_language),
        cmocka_unit_test (test_network_rules),
        cmocka_unit_test (test_shared_models),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
