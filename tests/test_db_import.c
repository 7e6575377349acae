/*
 * test_db_import.c - `resil import` as a process against a real
 * PostgreSQL/PostGIS, on the files under $RESIL_DATA_DIR (tests/data):
 *   - the IEEE 13, IEEE 123 and EPRI J1 circuits import with customer
 *     counts equal to the "New Load." lines of their files (numcust 1), and
 *     the stored rows equal the printed counts; importing J1 again is
 *     "unchanged", under the same name with other units is refused;
 *   - both SWMM models (pump-control, and the hand-written lift-station
 *     model in US survey feet with a station far outside J1) attach to
 *     suitable areas with node, conduit and pump rows equal to the row
 *     counts of their sections; a second import replaces the sewer rows
 *     instead of adding to them;
 *   - the HRRR 10u GRIB2 field over J1 (placed in UTM 17N) becomes a
 *     one-hour catalogue event whose patch values lie within the field's
 *     range at the patches' centres (eccodes nearest point, weather.h);
 *   - outage snapshots over the synthetic tiny area give one curated event
 *     whose hourly observed counts equal an independent ST_Intersects count,
 *     and it lands in the catalogue; weather imported for it keeps its
 *     observed series;
 *   - survey points placed on customer points join to those customers'
 *     feeders;
 *   - bad files (truncated OpenDSS, a line to a bus without coordinates, an
 *     unknown SWMM section, a GRIB file without the asked field, a CSV with
 *     a missing row, an invalid GeoJSON polygon, a bad survey number) each
 *     exit 1 with a message naming the file and leave the row count of every
 *     resil table exactly as it was.
 */
#include <ctype.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <strings.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "catalogue.h"
#include "db.h"
#include "db_area.h"
#include "synth.h"
#include "testdb.h"
#include "weather.h"

static char s_db[128], s_ci[4096], s_dir[4096], s_data[4096];

static int setup (void **state)
{
    const char *data = getenv ("RESIL_DATA_DIR");
    if (!data || !*data) {
        fprintf (stderr, "RESIL_DATA_DIR is not set: run the test through ctest\n");
        return -1;
    }
    snprintf (s_data, sizeof s_data, "%s", data);
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-test-import-%d", (int) getpid ());
    mkdir (s_dir, 0755);
    return tu_db_open ("resil_test_db_import", s_db, sizeof s_db, s_ci, sizeof s_ci, NULL);
}

static int teardown (void **state)
{
    tu_db_drop (s_db);
    char cmd[4200];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    if (system (cmd) != 0)
        fprintf (stderr, "teardown: cannot remove %s\n", s_dir);
    return 0;
}

/* ---- running resil import -------------------------------------------- */

static char s_out[1 << 16], s_errtext[1 << 14];

/* Runs `resil import ARGS... --db CONNINFO`; stdout into s_out, stderr
 * into s_errtext; returns the exit code. The argument list ends at NULL. */
static int run_resil_v (const char *verb, const char *first, va_list ap)
{
    char *argv[64];
    int n = 0;
    argv[n++] = "resil";
    argv[n++] = tu_arg (verb);
    for (const char *a = first; a && n < 60; a = va_arg (ap, const char *))
        argv[n++] = tu_arg (a);
    argv[n++] = "--db";
    argv[n++] = s_ci;
    argv[n] = NULL;
    char out[4200], log[4200];
    snprintf (out, sizeof out, "%s/out.txt", s_dir);
    snprintf (log, sizeof log, "%s/err.txt", s_dir);
    unlink (out);
    unlink (log);
    /* tu_spawn sends stderr to log and stdout to out. */
    pid_t pid = tu_spawn (argv, log, out);
    int rc = tu_wait (pid, 300);
    char *o = tu_read_file (out), *e = tu_read_file (log);
    snprintf (s_out, sizeof s_out, "%s", o ? o : "");
    snprintf (s_errtext, sizeof s_errtext, "%s", e ? e : "");
    free (o);
    free (e);
    if (rc != 0 && rc != 1)
        fprintf (stderr, "resil %s exit %d\nstdout:\n%s\nstderr:\n%s\n", verb, rc, s_out,
                 s_errtext);
    return rc;
}

/* Runs `resil import ARGS... --db TESTDB`, stdout in s_out, stderr in s_errtext. */
static int run_import (const char *first, ...)
{
    va_list ap;
    va_start (ap, first);
    int rc = run_resil_v ("import", first, ap);
    va_end (ap);
    return rc;
}

/* Runs `resil export ARGS... --db TESTDB`. */
static int run_export (const char *first, ...)
{
    va_list ap;
    va_start (ap, first);
    int rc = run_resil_v ("export", first, ap);
    va_end (ap);
    return rc;
}

/* The value of "key: value" in s_out, as a number; -1 when absent. */
static double out_num (const char *key)
{
    char pat[128];
    snprintf (pat, sizeof pat, "\n%s: ", key);
    char buf[sizeof s_out + 2];
    snprintf (buf, sizeof buf, "\n%s", s_out);
    const char *p = strstr (buf, pat);
    return p ? strtod (p + strlen (pat), NULL) : -1;
}

static long q (const char *fmt, ...) __attribute__ ((format (printf, 1, 2)));
static long q (const char *fmt, ...)
{
    char sql[4096];
    va_list ap;
    va_start (ap, fmt);
    vsnprintf (sql, sizeof sql, fmt, ap);
    va_end (ap);
    return tu_query_long (s_ci, sql);
}

/* Row counts of every table in schema resil, as one text block (one
 * query: query_to_xml runs the count of each table). */
static char *all_counts (void)
{
    char *t = tu_query_text (
        s_ci, "SELECT tablename, (xpath ('/row/c/text()', query_to_xml (format ('SELECT count(*) "
              "AS c FROM resil.%I', tablename), false, true, '')))[1]::text FROM pg_tables "
              "WHERE schemaname = 'resil' ORDER BY tablename");
    assert_non_null (t);
    assert_non_null (strstr (t, "areas|"));
    return t;
}

/* Expects a refused import that names needle and changes no table. */
#define EXPECT_REFUSED(needle, ...)                                      \
    do {                                                                 \
        char *before_ = all_counts ();                                   \
        int rc_ = run_import (__VA_ARGS__, NULL);                        \
        if (rc_ != 1 || !strstr (s_errtext, needle))                     \
            fprintf (stderr, "expected refusal naming '%s', got %d: %s\n", needle, rc_, \
                     s_errtext);                                         \
        assert_int_equal (rc_, 1);                                       \
        assert_non_null (strstr (s_errtext, needle));                    \
        char *after_ = all_counts ();                                    \
        assert_string_equal (before_, after_);                           \
        free (before_);                                                  \
        free (after_);                                                   \
    } while (0)

/* ---- independent counts from the files ---------------------------------- */

/* Lines starting with "New Load." (any case) in a file. */
static long count_new_loads (const char *path)
{
    FILE *f = fopen (path, "r");
    assert_non_null (f);
    char line[4096];
    long n = 0;
    while (fgets (line, sizeof line, f)) {
        char *s = line;
        while (isspace ((unsigned char) *s))
            s++;
        if (!strncasecmp (s, "new", 3) && isspace ((unsigned char) s[3])) {
            s += 3;
            while (isspace ((unsigned char) *s))
                s++;
            if (!strncasecmp (s, "load.", 5))
                n++;
        }
    }
    fclose (f);
    return n;
}

/* Data rows (not blank, not ';' comments) of a SWMM section. */
static long count_section (const char *path, const char *section)
{
    FILE *f = fopen (path, "r");
    assert_non_null (f);
    static char line[1 << 16];
    long n = 0;
    int in = 0;
    while (fgets (line, sizeof line, f)) {
        char *s = line;
        while (isspace ((unsigned char) *s))
            s++;
        if (*s == '[') {
            in = !strncasecmp (s, section, strlen (section));
            continue;
        }
        if (in && *s && *s != ';')
            n++;
    }
    fclose (f);
    return n;
}

static void path_of (char *buf, size_t len, const char *rel)
{
    snprintf (buf, len, "%s/%s", s_data, rel);
}

static void write_file (const char *name, const char *text, char *path, size_t len)
{
    snprintf (path, len, "%s/%s", s_dir, name);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fputs (text, f);
    fclose (f);
}

/* ---- OpenDSS ------------------------------------------------------------- */

static void check_area_rows (const char *name)
{
    long id = q ("SELECT area_id FROM resil.areas WHERE name = '%s'", name);
    assert_true (id > 0);
    assert_int_equal (q ("SELECT count(*) FROM resil.nodes WHERE area_id = %ld", id),
                      (long) out_num ("nodes"));
    assert_int_equal (q ("SELECT count(*) FROM resil.components WHERE area_id = %ld", id),
                      (long) out_num ("components"));
    assert_int_equal (q ("SELECT count(*) FROM resil.customers WHERE area_id = %ld", id),
                      (long) out_num ("customer_points"));
    assert_int_equal (q ("SELECT sum(customers) FROM resil.customers WHERE area_id = %ld", id),
                      (long) out_num ("customers"));
    assert_int_equal (q ("SELECT count(*) FROM resil.patches WHERE area_id = %ld", id),
                      (long) out_num ("patches"));
    /* A radial tree: one edge per node but the root. */
    assert_int_equal ((long) out_num ("components") + 1, (long) out_num ("nodes"));
    assert_int_equal (q ("SELECT count(*) FROM resil.components WHERE area_id = %ld AND "
                         "ST_SRID (geom) <> 32617", id), 0);
}

static void import_circuits (void)
{
    char p[4200], f1[4200], f2[4200];
    path_of (p, sizeof p, "opendss/ieee/13Bus/IEEE13Nodeckt.dss");
    assert_int_equal (run_import ("opendss", "--name", "ieee13", "--srid", "32617",
                                  "--coord-unit", "ft", p, NULL), 0);
    assert_int_equal ((long) out_num ("customers"), count_new_loads (p));
    check_area_rows ("ieee13");

    path_of (p, sizeof p, "opendss/ieee/123Bus/Run_IEEE123Bus.DSS");
    path_of (f1, sizeof f1, "opendss/ieee/123Bus/IEEE123Loads.DSS");
    assert_int_equal (run_import ("opendss", "--name", "ieee123", "--srid", "32617",
                                  "--coord-unit", "ft", p, NULL), 0);
    assert_int_equal ((long) out_num ("customers"), count_new_loads (f1));
    assert_int_equal ((long) out_num ("switches"), 8); /* IEEE123Switches.dss: 8 switches */
    check_area_rows ("ieee123");

    /* EPRI J1: state-plane-like feet read as US survey feet in UTM 17N,
     * which places it near 39.3 N, 81.2 W, inside the HRRR grid. */
    path_of (p, sizeof p, "opendss/epri-j1/Master_noPV.dss");
    path_of (f1, sizeof f1, "opendss/epri-j1/LoadsInd.dss");
    path_of (f2, sizeof f2, "opendss/epri-j1/Substation.dss");
    assert_int_equal (run_import ("opendss", "--name", "j1", "--srid", "32617", "--coord-unit",
                                  "us-ft", p, NULL), 0);
    assert_int_equal ((long) out_num ("customers"), count_new_loads (f1) + count_new_loads (f2));
    assert_int_equal ((long) out_num ("coord_rows"), 3440); /* SOURCE.txt: 3440 coords */
    check_area_rows ("j1");
    assert_non_null (strstr (s_out, "status: stored"));

    /* Again: unchanged, nothing added. */
    char *before = all_counts ();
    assert_int_equal (run_import ("opendss", "--name", "j1", "--srid", "32617", "--coord-unit",
                                  "us-ft", p, NULL), 0);
    assert_non_null (strstr (s_out, "status: unchanged"));
    char *after = all_counts ();
    assert_string_equal (before, after);
    free (before);
    free (after);
    /* The same name for a different network is refused. */
    EXPECT_REFUSED ("already stored", "opendss", "--name", "j1", "--srid", "32617",
                    "--coord-unit", "m", p);
}

static void test_opendss_and_bad_circuits (void **state)
{
    import_circuits ();
    char p[4200], m[4200];
    /* A line to a bus that Buscoords does not place. */
    write_file ("coords.csv", "src, 0, 0\nb1, 100, 0\n", p, sizeof p);
    write_file ("nocoord.dss",
                "Clear\nNew Circuit.bad bus1=src basekv=12.47\n"
                "New Line.l1 bus1=src bus2=b1 length=100 units=m\n"
                "New Line.l2 bus1=b1 bus2=b2 length=100 units=m\n"
                "New Load.ld1 bus1=b2 kw=5 kv=12.47\nBuscoords coords.csv\n",
                m, sizeof m);
    EXPECT_REFUSED ("nocoord.dss", "opendss", "--name", "bad1", "--srid", "32617",
                    "--require-coords", m);
    assert_non_null (strstr (s_errtext, "b2"));
    /* Without --require-coords b2 is placed at b1, the bus it hangs off. */
    assert_int_equal (run_import ("opendss", "--check", m, NULL), 0);
    assert_int_equal ((long) out_num ("buses_placed"), 1);
    /* Truncated: a quote left open in the last line. */
    write_file ("trunc.dss", "Clear\nNew Circuit.bad bus1=src basekv=12.47\n"
                             "New Line.l1 bus1=src bus2=\"b1", m, sizeof m);
    EXPECT_REFUSED ("trunc.dss", "opendss", "--name", "bad2", "--srid", "32617", m);
    EXPECT_REFUSED ("--srid", "opendss", "--name", "bad3", "--srid", "-5", m);
}

/* `resil export opendss` of a stored area, imported back under another
 * name: the same network in the database (test_opendss_export checks it
 * edge by edge without one). */
static void test_opendss_export (void **state)
{
    (void) state;
    char p[4200], dir[4200], m[4300];
    path_of (p, sizeof p, "opendss/epri-j1/Master_noPV.dss");
    if (q ("SELECT count(*) FROM resil.areas WHERE name = 'j1'") == 0)
        assert_int_equal (run_import ("opendss", "--name", "j1", "--srid", "32617",
                                      "--coord-unit", "us-ft", p, NULL), 0);
    snprintf (dir, sizeof dir, "%s/j1-export", s_dir);
    assert_int_equal (run_export ("opendss", "--area", "j1", dir, NULL), 0);
    assert_int_equal ((long) out_num ("components"),
                      q ("SELECT count(*) FROM resil.components c JOIN resil.areas a USING "
                         "(area_id) WHERE a.name = 'j1'"));
    snprintf (m, sizeof m, "%s/Master.dss", dir);
    assert_int_equal (run_import ("opendss", "--name", "j1x", "--srid", "32617", m, NULL), 0);
    /* Per kind and construction: count, total length (mm), customers. */
#define AGG(name)                                                                         \
    "SELECT string_agg (format ('%s %s %s %s', kind, overhead, n, mm), ',' ORDER BY kind, "  \
    "overhead) FROM (SELECT kind, overhead, count(*) AS n, round (sum (length_m) * 1000) AS " \
    "mm FROM resil.components c JOIN resil.areas a USING (area_id) WHERE a.name = '" name    \
    "' GROUP BY 1, 2) s"
    char *a1 = tu_query_text (s_ci, AGG ("j1"));
    char *a2 = tu_query_text (s_ci, AGG ("j1x"));
#undef AGG
    assert_non_null (a1);
    assert_non_null (a2);
    assert_string_equal (a1, a2);
    free (a1);
    free (a2);
    assert_int_equal (q ("SELECT sum(customers) FROM resil.customers c JOIN resil.areas a USING "
                         "(area_id) WHERE a.name = 'j1'"),
                      q ("SELECT sum(customers) FROM resil.customers c JOIN resil.areas a USING "
                         "(area_id) WHERE a.name = 'j1x'"));
    /* The same footprint: every stored node of one lies on a node of the other. */
    assert_int_equal (q ("SELECT count(*) FROM resil.nodes n JOIN resil.areas a USING (area_id) "
                         "WHERE a.name = 'j1x' AND NOT EXISTS (SELECT 1 FROM resil.nodes o JOIN "
                         "resil.areas b USING (area_id) WHERE b.name = 'j1' AND ST_Equals "
                         "(o.geom, n.geom))"), 0);
    /* An unknown area is refused, naming the stored ones. */
    assert_int_equal (run_export ("opendss", "--area", "nope", dir, NULL), 1);
    assert_non_null (strstr (s_errtext, "nope"));
}

/* ---- SWMM ---------------------------------------------------------------- */

static void check_sewer (const char *area, const char *inp)
{
    long id = q ("SELECT area_id FROM resil.areas WHERE name = '%s'", area);
    long nodes = count_section (inp, "[JUNCTIONS]") + count_section (inp, "[OUTFALLS]") +
                 count_section (inp, "[STORAGE]") + count_section (inp, "[DIVIDERS]");
    long links = count_section (inp, "[CONDUITS]") + count_section (inp, "[ORIFICES]") +
                 count_section (inp, "[WEIRS]") + count_section (inp, "[OUTLETS]");
    assert_int_equal (q ("SELECT count(*) FROM resil.sewer_nodes WHERE area_id = %ld", id), nodes);
    assert_int_equal (q ("SELECT count(*) FROM resil.conduits WHERE area_id = %ld", id), links);
    assert_int_equal (q ("SELECT count(*) FROM resil.pumps WHERE area_id = %ld", id),
                      count_section (inp, "[PUMPS]"));
    assert_int_equal (q ("SELECT n_sewer_nodes FROM resil.areas WHERE area_id = %ld", id), nodes);
    /* Every pump is powered from a bus of this area. */
    assert_int_equal (q ("SELECT count(*) FROM resil.pumps p LEFT JOIN resil.nodes n ON "
                         "n.area_id = p.area_id AND n.node_id = p.power_node WHERE "
                         "p.area_id = %ld AND n.node_id IS NULL", id), 0);
}

static void test_swmm (void **state)
{
    if (q ("SELECT count(*) FROM resil.areas WHERE name = 'j1'") != 1)
        import_circuits ();
    char p[4200], bad[4200];
    /* The pump-control model (feet) shifted onto the IEEE 123 feeder. */
    path_of (p, sizeof p, "swmm/pump-control/Pump_Control_Model.inp");
    assert_int_equal (run_import ("swmm", "--area", "ieee123", "--coord-unit", "ft", "--offset",
                                  "-414900,-130400", p, NULL), 0);
    assert_int_equal ((long) out_num ("pumps"), count_section (p, "[PUMPS]"));
    check_sewer ("ieee123", p);
    /* A second import replaces the rows rather than adding to them. */
    assert_int_equal (run_import ("swmm", "--area", "ieee123", "--coord-unit", "ft", "--offset",
                                  "-414900,-130400", p, NULL), 0);
    assert_int_equal ((long) out_num ("replaced_sewer_nodes"),
                      (long) out_num ("stored_sewer_nodes"));
    check_sewer ("ieee123", p);

    /* The hand-written lift stations (US survey feet) shifted so that the
     * centre of their main district, (1008000, 506000) ft, falls on the
     * centre of J1's buses, about (484619, 4353702) m. The remote station
     * 40-1WW, 36,000 ft east of that centre, then lies some 4.6 km east of
     * J1's easternmost bus (x 491003 m): beyond the default 500 m, within
     * 20 km. */
    path_of (p, sizeof p, "swmm/handmade/Lift_Stations.inp");
    EXPECT_REFUSED ("--max-pump-distance", "swmm", "--area", "j1", "--coord-unit", "us-ft",
                    "--offset", "177400,4199500", p);
    assert_non_null (strstr (s_errtext, "40-1PUMP"));
    assert_int_equal (run_import ("swmm", "--area", "j1", "--coord-unit", "us-ft", "--offset",
                                  "177400,4199500", "--max-pump-distance", "20000", p, NULL), 0);
    assert_int_equal ((long) out_num ("junctions"), 14); /* SOURCE.txt counts */
    assert_int_equal ((long) out_num ("pumps"), 4);
    assert_int_equal ((long) out_num ("vertices"), 11);
    check_sewer ("j1", p);
    /* The remote station (the easternmost pump) is fed from the bus that
     * PostGIS' own nearest-neighbour order puts first, 4 to 20 km away. */
    long j1 = q ("SELECT area_id FROM resil.areas WHERE name = 'j1'");
    assert_int_equal (q ("WITH p AS (SELECT power_node, geom FROM resil.pumps WHERE area_id = %ld "
                         "ORDER BY ST_X (geom) DESC LIMIT 1) SELECT count(*) FROM p WHERE "
                         "p.power_node = (SELECT node_id FROM resil.nodes n WHERE n.area_id = %ld "
                         "ORDER BY n.geom <-> p.geom LIMIT 1) AND (SELECT min (ST_Distance "
                         "(n.geom, p.geom)) FROM resil.nodes n WHERE n.area_id = %ld) BETWEEN "
                         "4000 AND 20000", j1, j1, j1), 1);

    /* Bad: an unknown section. */
    write_file ("bad.inp", "[TITLE]\nbad\n[JUNCTIONS]\nJ1 0 0 0 0 0\n[NOSUCH]\nx\n", bad,
                sizeof bad);
    EXPECT_REFUSED ("bad.inp", "swmm", "--area", "ieee13", bad);
    EXPECT_REFUSED ("not stored", "swmm", "--area", "nowhere", p);
}

/* ---- Weather ------------------------------------------------------------- */

static void test_weather_grib_and_csv (void **state)
{
    if (q ("SELECT count(*) FROM resil.areas WHERE name = 'j1'") != 1)
        import_circuits ();
    char g[4200], csv[4200];
    path_of (g, sizeof g, "grib2/hrrr-10u/hrrr.t06z.wrfsfcf01-UGRD.grib2");
    assert_int_equal (run_import ("weather", "--area", "j1", "--event", "hrrr-0722", "--start",
                                  "2023-07-22T07Z", "--hours", "1", "--field", "10u", g, NULL),
                      0);
    long np = q ("SELECT n_patches FROM resil.areas WHERE name = 'j1'");
    assert_int_equal ((long) out_num ("patches"), np);
    assert_int_equal ((long) out_num ("hours"), 1);
    assert_int_equal (q ("SELECT cardinality (gust) FROM resil.catalogue_events WHERE "
                         "name = 'hrrr-0722'"), np);
    /* Every patch value is an average of grid values near the patch, so it
     * lies within the range of the field at the patch corners' nearest
     * points, widened by the field's spread over the whole area. */
    char *ll = tu_query_text (s_ci,
        "SELECT ST_Y (p), ST_X (p) FROM (SELECT ST_Transform (ST_Centroid (geom), 4326) p "
        "FROM resil.patches JOIN resil.areas USING (area_id) WHERE name = 'j1') t");
    assert_non_null (ll);
    double lo = INFINITY, hi = -INFINITY;
    char err[512];
    for (char *line = strtok (ll, "\n"); line; line = strtok (NULL, "\n")) {
        double lat = strtod (line, NULL), lon = strtod (strchr (line, '|') + 1, NULL), v;
        assert_int_equal (weather_value_nearest (g, WEATHER_NAMED, "10u", lat, lon, &v, NULL,
                                                 NULL, err, sizeof err), 0);
        lo = fmin (lo, v);
        hi = fmax (hi, v);
    }
    free (ll);
    double spread = hi - lo + 1.0;
    assert_true (out_num ("gust_min") >= lo - spread);
    assert_true (out_num ("gust_max") <= hi + spread);

    /* A GRIB file without the asked field. */
    EXPECT_REFUSED ("hrrr.t06z.wrfsfcf01-UGRD.grib2", "weather", "--area", "j1", "--event",
                    "nogust", "--start", "2023-07-22T07Z", "--hours", "1", "--field", "gust", g);
    /* A CSV with a missing (patch, hour) row. */
    write_file ("short.csv", "patch,hour,gust\n0,0,10\n", csv, sizeof csv);
    EXPECT_REFUSED ("short.csv", "weather", "--area", "j1", "--event", "short", "--start",
                    "2023-07-22T07Z", "--hours", "2", "--csv", csv);
    EXPECT_REFUSED ("--start", "weather", "--area", "j1", "--event", "x", "--start",
                    "yesterday", "--hours", "2", "--csv", csv);
}

/* ---- Outages, catalogue and survey on the synthetic tiny area ------------ */

static void write_snapshot (const char *poly_geojson, int hour, char *path, size_t len)
{
    char name[64], text[8192];
    snprintf (name, sizeof name, "snap_20230824T%02d00Z.geojson", hour);
    if (poly_geojson)
        snprintf (text, sizeof text,
                  "{\"type\":\"FeatureCollection\",\"features\":[{\"type\":\"Feature\","
                  "\"properties\":{},\"geometry\":%s}]}", poly_geojson);
    else
        snprintf (text, sizeof text, "{\"type\":\"FeatureCollection\",\"features\":[]}");
    write_file (name, text, path, len);
}

static void test_outages_catalogue_survey (void **state)
{
    char err[1024];
    PGconn *c = db_connect (s_ci, err, sizeof err);
    assert_non_null (c);
    area_t *a = synth_area ("tiny", 5, err, sizeof err);
    assert_non_null (a);
    int32_t id = 0;
    assert_int_equal (db_store_area (c, a, &id, err, sizeof err), 0);

    /* The west half of the customers' extent, in lon/lat. */
    char sql[1024];
    snprintf (sql, sizeof sql,
              "WITH e AS (SELECT ST_Extent (geom) b FROM resil.customers WHERE area_id = %d) "
              "SELECT ST_AsGeoJSON (ST_Transform (ST_SetSRID (ST_MakeEnvelope (ST_XMin (b) - 1, "
              "ST_YMin (b) - 1, (ST_XMin (b) + ST_XMax (b)) / 2, ST_YMax (b) + 1), 32617), 4326), 9)"
              " FROM e", (int) id);
    char *poly = tu_query_text (s_ci, sql);
    assert_non_null (poly);
    poly[strcspn (poly, "\n")] = '\0';
    /* Hours 0..7 out, hour 8 nothing: one 8-hour event. */
    char paths[9][4200];
    for (int h = 0; h < 9; h++)
        write_snapshot (h < 8 ? poly : NULL, h, paths[h], sizeof paths[h]);
    /* Independent count: customers whose point lies in the polygon. */
    snprintf (sql, sizeof sql,
              "SELECT sum(customers) FROM resil.customers WHERE area_id = %d AND feeder IS NOT "
              "NULL AND ST_Intersects (geom, ST_Transform (ST_SetSRID (ST_GeomFromGeoJSON ('%s'), "
              "4326), 32617))", (int) id, poly);
    long inside = tu_query_long (s_ci, sql);
    assert_true (inside > 0);

    /* An invalid polygon (a bow tie) first: refused, nothing changes. */
    char bad[4200];
    write_snapshot ("{\"type\":\"Polygon\",\"coordinates\":[[[-83,42.3],[-82.9,42.4],"
                    "[-82.9,42.3],[-83,42.4],[-83,42.3]]]}", 10, bad, sizeof bad);
    EXPECT_REFUSED ("snap_20230824T1000Z.geojson", "outages", "--area", a->name, bad);

    assert_int_equal (run_import ("outages", "--area", a->name, paths[0], paths[1], paths[2],
                                  paths[3], paths[4], paths[5], paths[6], paths[7], paths[8],
                                  NULL), 0);
    assert_int_equal ((long) out_num ("events"), 1);
    assert_non_null (strstr (s_out, "event: "));
    char *obs = tu_query_text (s_ci, "SELECT name, array_to_string (observed, ','), "
                                     "observed_source, n_hours FROM resil.catalogue_events "
                                     "WHERE observed_source = 'curated'");
    assert_non_null (obs);
    char want[256];
    snprintf (want, sizeof want, "|%ld,%ld,%ld,%ld,%ld,%ld,%ld,%ld|curated|8\n", inside, inside,
              inside, inside, inside, inside, inside, inside);
    if (!strstr (obs, want))
        fprintf (stderr, "catalogue: %s\nwant: %s\n", obs, want);
    assert_non_null (strstr (obs, want));
    char ev_name[64];
    snprintf (ev_name, sizeof ev_name, "%.*s", (int) strcspn (obs, "|"), obs);
    free (obs);

    /* Weather for the curated event keeps its observed series. */
    char csv[4200], line[64];
    snprintf (csv, sizeof csv, "%s/tiny-gusts.csv", s_dir);
    FILE *f = fopen (csv, "w");
    fprintf (f, "patch,hour,gust\n");
    for (uint32_t h = 0; h < 8; h++)
        for (uint32_t p = 0; p < a->n_patches; p++) {
            snprintf (line, sizeof line, "%u,%u,%.1f\n", p, h, 20.0 + h + 0.5 * p);
            fputs (line, f);
        }
    fclose (f);
    assert_int_equal (run_import ("weather", "--area", a->name, "--event", ev_name, "--start",
                                  "2023-08-24T00Z", "--hours", "8", "--csv", csv, NULL), 0);
    assert_int_equal ((long) out_num ("observed_hours"), 8);
    event_t ev;
    bool weather = false;
    assert_int_equal (catalogue_load_event (c, id, ev_name, &ev, &weather, err, sizeof err), 0);
    assert_true (weather);
    assert_int_equal (ev.n_observed, 8);
    assert_int_equal (ev.observed[3], (uint32_t) inside);
    assert_int_equal (ev.n_patches, a->n_patches);
    assert_true (ev.gust[1 * a->n_patches + 1] == 21.5f);
    event_free (&ev);
    /* Re-curating keeps the weather and the observed series. */
    assert_int_equal (run_import ("outages", "--area", a->name, paths[8], NULL), 0);
    assert_int_equal (catalogue_load_event (c, id, ev_name, &ev, &weather, err, sizeof err), 0);
    assert_true (weather && ev.n_observed == 8);
    event_free (&ev);

    /* Survey points on three customer points join to their feeders. */
    snprintf (sql, sizeof sql,
              "SELECT ST_X (geom), ST_Y (geom), feeder FROM resil.customers WHERE area_id = %d "
              "AND feeder IS NOT NULL ORDER BY cust_id LIMIT 3", (int) id);
    char *pts = tu_query_text (s_ci, sql);
    assert_non_null (pts);
    snprintf (csv, sizeof csv, "%s/survey.csv", s_dir);
    f = fopen (csv, "w");
    fprintf (f, "x,y,response\n");
    long feeders[3];
    int k = 0;
    for (char *l = strtok (pts, "\n"); l && k < 3; l = strtok (NULL, "\n"), k++) {
        double x = strtod (l, &l);
        double y = strtod (l + 1, &l);
        feeders[k] = strtol (l + 1, NULL, 10);
        fprintf (f, "%.17g,%.17g,%d\n", x, y, k % 2);
    }
    fclose (f);
    free (pts);
    assert_int_equal (run_import ("survey", "--area", a->name, "--csv", csv, NULL), 0);
    assert_int_equal ((long) out_num ("points"), 3);
    assert_int_equal ((long) out_num ("joined"), 3);
    for (int i = 0; i < 3; i++)
        assert_int_equal (q ("SELECT feeder FROM resil.survey_points WHERE area_id = %d AND "
                             "point_id = %d", (int) id, i), feeders[i]);
    /* Bad number: refused, the three points stay. */
    char bcsv[4200];
    write_file ("bad-survey.csv", "lon,lat,response\n-83.0,42.3,1\n-83.0,north,0\n", bcsv,
                sizeof bcsv);
    EXPECT_REFUSED ("bad-survey.csv:3", "survey", "--area", a->name, "--csv", bcsv);
    area_destroy (&a);
    free (poly);
    PQfinish (c);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_opendss_and_bad_circuits),
        cmocka_unit_test (test_opendss_export),
        cmocka_unit_test (test_swmm),
        cmocka_unit_test (test_weather_grib_and_csv),
        cmocka_unit_test (test_outages_catalogue_survey),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
