/*
 * test_db_outages.c - common/outages.c against a real PostgreSQL/PostGIS: a
 * hand-built area of three feeders in EPSG:32617 near Detroit, GeoJSON
 * snapshot files whose lon/lat boxes are computed by PostGIS ST_Transform
 * around known customers, then the per-feeder hourly counts, the hour
 * states (snapshot, held, missing, superseded), the curated event with its
 * interpolated artifact hour, and refusals of bad files that must leave
 * every table exactly as it was. The database is created fresh for this
 * program and dropped at the end.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "db.h"
#include "outages.h"
#include "snapshot.h"
#include "testdb.h"
#include "testarea.h"

#define SRID 32617
#define AREA "outage-test"
#define X0 330000.0
#define Y0 4690000.0

static char s_db[128], s_ci[4096], s_dir[256];
static PGconn *s_conn;

/* Three feeders f = 0, 1, 2, each a root bus at (X0 + 1000 f, Y0) and a
 * chain of ten buses k = 1..10 every 100 m east; one premise of 10
 * customers 5 m north of each chain bus: 100 customers per feeder. */
static area_t *make_area (void)
{
    area_t *a = area_new (33, 30, 3, 30, 1, 1);
    if (!a)
        return NULL;
    snprintf (a->name, sizeof a->name, "%s", AREA);
    a->srid = SRID;
    for (uint32_t f = 0; f < 3; f++) {
        uint32_t root = f * 11;
        a->feeder_root[f] = root;
        for (uint32_t k = 0; k <= 10; k++) {
            a->node_x[root + k] = X0 + 1000.0 * f + 100.0 * k;
            a->node_y[root + k] = Y0;
        }
        for (uint32_t k = 1; k <= 10; k++) {
            uint32_t e = f * 10 + (k - 1), c = e;
            a->edge_from[e] = root + k - 1;
            a->edge_to[e] = root + k;
            a->edge_kind[e] = k == 1 ? KIND_PRIMARY : KIND_SECONDARY;
            a->edge_overhead[e] = 1;
            a->edge_length[e] = 100;
            a->edge_feeder[e] = f;
            a->cust_node[c] = root + k;
            a->cust_count[c] = 10;
            a->cust_x[c] = a->node_x[root + k];
            a->cust_y[c] = Y0 + 5;
        }
    }
    double box[4] = {X0 - 1000, Y0 - 1000, X0 + 4000, Y0 + 1000};
    memcpy (a->patch_box, box, sizeof box);
    a->depot_x[0] = X0;
    a->depot_y[0] = Y0 - 200;
    return a;
}

static int store_area (void)
{
    area_t *a = make_area ();
    study_t s;
    ta_study_init (&s, "outage-test", "outage-test-000000000001", 1, 1, 1, 1);
    char err[512];
    int rc = db_store_study (s_conn, &s, a, NULL, 0, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "db_store_study: %s\n", err);
    study_clear (&s);
    area_destroy (&a);
    return rc;
}

static int setup (void **state)
{
    if (tu_db_open ("resil_test_db_outages", s_db, sizeof s_db, s_ci, sizeof s_ci, &s_conn) != 0)
        return -1;
    snprintf (s_dir, sizeof s_dir, "/tmp/resil_test_outages_%d", (int) getpid ());
    mkdir (s_dir, 0755);
    return store_area ();
}

static int teardown (void **state)
{
    char cmd[512];
    snprintf (cmd, sizeof cmd, "rm -rf %s", s_dir);
    if (system (cmd) != 0)
        fprintf (stderr, "teardown: could not remove %s\n", s_dir);
    tu_db_close (s_db, &s_conn);
    return 0;
}

/* ---- Building snapshot files ---------------------------------------------- */

/* GeoJSON (lon/lat) of a UTM box, transformed by PostGIS itself. */
static char *lonlat_env (double x0, double y0, double x1, double y1)
{
    char sql[512];
    snprintf (sql, sizeof sql,
              "SELECT ST_AsGeoJSON (ST_Transform (ST_MakeEnvelope (%.3f, %.3f, %.3f, %.3f, %d),"
              " 4326), 12)",
              x0, y0, x1, y1, SRID);
    char *t = tu_query_text (s_ci, sql);
    assert_non_null (t);
    t[strcspn (t, "\n")] = '\0';
    return t;
}

/* A box around the premises k = a..b of feeder f (40 m margins). */
static char *cust_box (int f, int a, int b)
{
    double xf = X0 + 1000.0 * f;
    return lonlat_env (xf + 100.0 * a - 40, Y0 - 50, xf + 100.0 * b + 40, Y0 + 50);
}

/* A MultiPolygon of two premise boxes, as one feature. */
static char *cust_multi (int f1, int a1, int b1, int f2, int a2, int b2)
{
    double x1 = X0 + 1000.0 * f1, x2 = X0 + 1000.0 * f2;
    char sql[1024];
    snprintf (sql, sizeof sql,
              "SELECT ST_AsGeoJSON (ST_Transform (ST_Collect ("
              "ST_MakeEnvelope (%.3f, %.3f, %.3f, %.3f, %d), "
              "ST_MakeEnvelope (%.3f, %.3f, %.3f, %.3f, %d)), 4326), 12)",
              x1 + 100.0 * a1 - 40, Y0 - 50, x1 + 100.0 * b1 + 40, Y0 + 50, SRID,
              x2 + 100.0 * a2 - 40, Y0 - 50, x2 + 100.0 * b2 + 40, Y0 + 50, SRID);
    char *t = tu_query_text (s_ci, sql);
    assert_non_null (t);
    t[strcspn (t, "\n")] = '\0';
    return t;
}

/* Writes a FeatureCollection of the geometries (NULL-terminated list; the
 * string "null" gives a feature without geometry) with an optional
 * timestamp member (raw JSON text). Returns the path in buf. */
static const char *write_snapshot (char *buf, size_t len, const char *name,
                                   const char *timestamp_json, const char *const *geoms)
{
    snprintf (buf, len, "%s/%s", s_dir, name);
    FILE *f = fopen (buf, "w");
    assert_non_null (f);
    fprintf (f, "{\"type\": \"FeatureCollection\",");
    if (timestamp_json)
        fprintf (f, " \"timestamp\": %s,", timestamp_json);
    fprintf (f, " \"features\": [");
    for (int i = 0; geoms && geoms[i]; i++)
        fprintf (f, "%s\n {\"type\": \"Feature\", \"properties\": {\"CUSTOMERS\": 9999}, "
                    "\"geometry\": %s}",
                 i ? "," : "", geoms[i]);
    fprintf (f, "]}\n");
    fclose (f);
    return buf;
}

/* Every table the import writes, as full-row checksums. */
static char *tables_state (void)
{
    return tu_query_text (
        s_ci,
        "SELECT (SELECT count(*) || ':' || coalesce (md5 (string_agg (t::text, ',' ORDER BY "
        "t::text)), '') FROM resil.outage_snapshots t),"
        " (SELECT count(*) || ':' || coalesce (md5 (string_agg (t::text, ',' ORDER BY t::text)), "
        "'') FROM resil.outage_hours t),"
        " (SELECT count(*) || ':' || coalesce (md5 (string_agg (t::text, ',' ORDER BY t::text)), "
        "'') FROM resil.outage_counts t),"
        " (SELECT count(*) || ':' || coalesce (md5 (string_agg (t::text, ',' ORDER BY t::text)), "
        "'') FROM resil.curated_events t)");
}

/* The scenario, hours from 2023-08-24T00Z (f0 = feeder 0 and so on):
 *   h0   empty collection (nothing out), time from the file name
 *   h1   f0 k1-3 (30) + f1 k1-2 (20)                            candidate, 50
 *   h2   f0 k1-3 and f0 k2-4 overlapping (40) + f1 k1-2 (20)    candidate, 60
 *   h3   as h1, plus a feature with a null geometry             candidate, 50
 *   h4   one box over the whole territory (300 of 300)          artifact
 *   h5   f0 k1-3 + MultiPolygon (f1 k1-2, f2 k1) (30+20+10)     candidate, 60
 *   h6   as h5, timestamp with a -04:00 offset (02:20 EDT)      candidate, 60
 *   h7   no file: held from h6                                   candidate, 60
 *   h8   08:10 as h1, then 08:50 f0 only (the later one counts)  30, one feeder
 *   h9   empty                                                   0
 *   h10  as h1 (Unix-seconds timestamp)                          candidate, 50
 *   h11  empty; h12-h14 held (0), h15-h19 missing
 *   h20-h24 as h1: a 5 hour run, dropped
 * Candidates h1-3, h5-7, h10 merge (gaps of 1 and 2 hours) into one event
 * h1..h10; h4 reads (50 + 60) / 2 = 55. */
static char **s_paths;
static size_t s_n_paths;

static void add_path (const char *p)
{
    s_paths = realloc (s_paths, (s_n_paths + 1) * sizeof *s_paths);
    s_paths[s_n_paths++] = strdup (p);
}

static void build_scenario (void)
{
    char *a = cust_box (0, 1, 3), *a2 = cust_box (0, 2, 4), *b = cust_box (1, 1, 2);
    char *all = lonlat_env (X0 - 100, Y0 - 100, X0 + 3200, Y0 + 100);
    char *bd = cust_multi (1, 1, 2, 2, 1, 1);
    char path[512], ts[64], name[64];
    const char *h_ab[] = {a, b, NULL};
    const char *h_aab[] = {a, a2, b, NULL};
    const char *h_abn[] = {a, "null", b, NULL};
    const char *h_all[] = {all, NULL};
    const char *h_abd[] = {a, bd, NULL};
    const char *h_a[] = {a, NULL};
    const char *none[] = {NULL};

    add_path (write_snapshot (path, sizeof path, "snap_20230824T0000Z.geojson", NULL, none));
    add_path (write_snapshot (path, sizeof path, "snap_20230824T0105Z.geojson", NULL, h_ab));
    add_path (write_snapshot (path, sizeof path, "h2.geojson", "\"2023-08-24T02:00:00Z\"", h_aab));
    add_path (write_snapshot (path, sizeof path, "h3.geojson", "\"2023-08-24T03:59:59.9Z\"", h_abn));
    add_path (write_snapshot (path, sizeof path, "h4.geojson", "\"2023-08-24T04:30Z\"", h_all));
    add_path (write_snapshot (path, sizeof path, "h5.geojson", "\"2023-08-24T05:00:00+00:00\"", h_abd));
    add_path (write_snapshot (path, sizeof path, "h6.geojson", "\"2023-08-24T02:20:00-04:00\"", h_abd));
    /* Written in reverse order on purpose: the later time wins, not the later file. */
    add_path (write_snapshot (path, sizeof path, "h8b.geojson", "\"2023-08-24T08:50:00Z\"", h_a));
    add_path (write_snapshot (path, sizeof path, "h8a.geojson", "\"2023-08-24T08:10:00Z\"", h_ab));
    add_path (write_snapshot (path, sizeof path, "snap_20230824T0900Z.geojson", NULL, none));
    /* 2023-08-24T10:00:00Z is 1692871200. */
    add_path (write_snapshot (path, sizeof path, "h10.geojson", "1692871200", h_ab));
    add_path (write_snapshot (path, sizeof path, "snap_20230824T1100Z.geojson", NULL, none));
    for (int h = 20; h <= 24; h++) {
        snprintf (name, sizeof name, "late%d.geojson", h);
        snprintf (ts, sizeof ts, "\"2023-08-%02dT%02d:15:00Z\"", 24 + h / 24, h % 24);
        add_path (write_snapshot (path, sizeof path, name, ts, h_ab));
    }
    free (a);
    free (a2);
    free (b);
    free (all);
    free (bd);
}

static void test_parse_time (void **state)
{
    int64_t t;
    assert_int_equal (snapshot_parse_time ("2023-08-24T21:15:00Z", NULL, &t), 0);
    assert_int_equal (t, 1692911700);
    assert_int_equal (snapshot_parse_time ("2023-08-24T17:15:00-04:00", NULL, &t), 0);
    assert_int_equal (t, 1692911700);
    assert_int_equal (snapshot_parse_time ("2024-02-29T00:00Z", NULL, &t), 0);
    assert_int_equal (t, 1709164800);
    assert_int_equal (snapshot_parse_time (NULL, "/x/y/dte_20230824T2115Z_v2.geojson", &t), 0);
    assert_int_equal (t, 1692911700);
    assert_int_equal (snapshot_parse_time ("2023-08-24T21:15:00", NULL, &t), -1); /* no zone */
    assert_int_equal (snapshot_parse_time ("2023-02-29T00:00Z", NULL, &t), -1);
    assert_int_equal (snapshot_parse_time ("2023-08-24", NULL, &t), -1);
    assert_int_equal (snapshot_parse_time (NULL, "snapshot.geojson", &t), -1);
    assert_int_equal (snapshot_parse_time (NULL, "x_20231324T2115Z.geojson", &t), -1);
}

static void test_import_counts_and_events (void **state)
{
    build_scenario ();
    outages_report_t rep;
    char err[1024] = "";
    int rc = outages_import_geojson (s_conn, AREA, (const char *const *) s_paths, s_n_paths, NULL,
                                     &rep, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "import: %s\n", err);
    assert_int_equal (rc, 0);
    outages_report_print (&rep, stderr);
    assert_int_equal (rep.n_files, 17);
    assert_int_equal (rep.n_snapshots, 17);
    assert_int_equal (rep.n_superseded, 1);
    assert_int_equal (rep.n_null_features, 1);
    /* 2+3+2+1+2+2+1+2+2 features in h1..h10 files, plus 5 x 2 late ones. */
    assert_int_equal (rep.n_features, 17 + 10);
    assert_int_equal (rep.n_hours, 25);
    assert_int_equal (rep.n_held_hours, 4);
    assert_int_equal (rep.n_missing_hours, 5);
    assert_int_equal (rep.n_artifact_hours, 1);
    assert_int_equal (rep.n_candidate_hours, 7 + 5);
    assert_int_equal (rep.n_events, 1);
    assert_int_equal (rep.n_dropped, 1);
    assert_int_equal (rep.max_customers_out, 300);
    assert_int_equal (rep.first_hour, 1692835200); /* 2023-08-24T00Z */

    /* Per-feeder counts for the hours that test the spatial rules. */
    char *t = tu_query_text (
        s_ci, "SELECT extract (hour FROM hour AT TIME ZONE 'UTC'), feeder, customers_out "
              "FROM resil.outage_counts WHERE hour < '2023-08-24T12:00Z' ORDER BY 1, 2");
    assert_non_null (t);
    const char *want =
        "1|0|30\n1|1|20\n"
        "2|0|40\n2|1|20\n"
        "3|0|30\n3|1|20\n"
        "4|0|100\n4|1|100\n4|2|100\n"
        "5|0|30\n5|1|20\n5|2|10\n"
        "6|0|30\n6|1|20\n6|2|10\n"
        "7|0|30\n7|1|20\n7|2|10\n"
        "8|0|30\n"
        "10|0|30\n10|1|20\n";
    assert_string_equal (t, want);
    free (t);

    t = tu_query_text (s_ci,
                       "SELECT extract (hour FROM h.hour AT TIME ZONE 'UTC'), state, customers_out, "
                       "feeders_over, artifact, candidate, s.source LIKE '%h8b.geojson' "
                       "FROM resil.outage_hours h LEFT JOIN resil.outage_snapshots s "
                       "USING (snapshot_id) WHERE h.hour IN ('2023-08-24T04:00Z', "
                       "'2023-08-24T07:00Z', '2023-08-24T08:00Z', '2023-08-24T13:00Z', "
                       "'2023-08-24T15:00Z') ORDER BY h.hour");
    assert_non_null (t);
    assert_string_equal (t, "4|snapshot|300|3|t|f|f\n"
                            "7|held|60|3|f|t|f\n"
                            "8|snapshot|30|1|f|f|t\n"
                            "13|held|0|0|f|f|f\n"
                            "15|missing|0|0|f|f|<null>\n");
    free (t);

    t = tu_query_text (s_ci, "SELECT name, start_time AT TIME ZONE 'UTC', n_hours, observed, "
                             "obs_peak, obs_duration, obs_auc, peak_time AT TIME ZONE 'UTC', "
                             "n_candidate_hours, artifact_hours, params->>'min_span' "
                             "FROM resil.curated_events ORDER BY event_no");
    assert_non_null (t);
    assert_string_equal (t, "outage-test-obs-20230824T01Z|2023-08-24 01:00:00|10|"
                            "{50,60,50,55,60,60,60,30,0,50}|60|10|475|2023-08-24 02:00:00|7|{3}|6\n");
    free (t);

    /* Stored footprints are valid MultiPolygons in the area's SRID. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.outage_snapshots WHERE "
                                           "geom IS NOT NULL AND (ST_SRID (geom) <> 32617 OR "
                                           "GeometryType (geom) <> 'MULTIPOLYGON' OR NOT "
                                           "ST_IsValid (geom))"),
                      0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.outage_snapshots "
                                           "WHERE geom IS NULL"),
                      3);
}

/* Re-importing a file replaces its snapshot; the derived rows come out the
 * same. Recomputing without files but with a 5 hour minimum span keeps the
 * late run too. */
static void test_reimport_and_recurate (void **state)
{
    const char *q_counts = "SELECT hour, feeder, customers_out FROM resil.outage_counts "
                           "ORDER BY 1, 2";
    char *before = tu_query_text (s_ci, q_counts);
    assert_non_null (before);
    outages_report_t rep;
    char err[1024] = "";
    const char *one[1] = {s_paths[1]};
    assert_int_equal (outages_import_geojson (s_conn, AREA, one, 1, NULL, &rep, err, sizeof err), 0);
    assert_int_equal (rep.n_files, 1);
    assert_int_equal (rep.n_replaced, 1);
    assert_int_equal (rep.n_snapshots, 17);
    char *after = tu_query_text (s_ci, q_counts);
    assert_non_null (after);
    assert_string_equal (before, after);
    free (before);
    free (after);
    /* Rows: 2 + 2 + 2 + 3 + 3 + 3 + 3 (held) + 1 + 2 in hours 1-10 and 5 x 2
     * late; customers 50 + 60 + 50 + 300 + 60 + 60 + 60 + 30 + 50 + 5 x 50. */
    char *sums = tu_query_text (s_ci, "SELECT count(*), sum (customers_out) FROM "
                                      "resil.outage_counts");
    assert_string_equal (sums, "31|970\n");
    free (sums);

    outages_options_t opt;
    outages_options_defaults (&opt);
    opt.curate.min_span = 5;
    assert_int_equal (outages_import_geojson (s_conn, AREA, NULL, 0, &opt, &rep, err, sizeof err), 0);
    assert_int_equal (rep.n_events, 2);
    assert_int_equal (rep.n_dropped, 0);
    char *t = tu_query_text (s_ci, "SELECT event_no, name, n_hours, observed, obs_auc FROM "
                                   "resil.curated_events ORDER BY event_no");
    assert_string_equal (t, "0|outage-test-obs-20230824T01Z|10|{50,60,50,55,60,60,60,30,0,50}|475\n"
                            "1|outage-test-obs-20230824T20Z|5|{50,50,50,50,50}|250\n");
    free (t);
    /* Back to the defaults for the tests that follow. */
    assert_int_equal (outages_import_geojson (s_conn, AREA, NULL, 0, NULL, &rep, err, sizeof err), 0);
    assert_int_equal (rep.n_events, 1);
}

/* Imports a good file followed by bad_path; it must fail with a message
 * holding each of the wanted parts and change nothing. */
static void expect_refused (const char *bad_path, const char *want1, const char *want2)
{
    char *before = tables_state ();
    assert_non_null (before);
    char good[512];
    char *a = cust_box (0, 1, 1), *b = cust_box (1, 1, 1);
    const char *g[] = {a, b, NULL};
    write_snapshot (good, sizeof good, "good_20230825T0300Z.geojson", NULL, g);
    free (a);
    free (b);
    const char *paths[2] = {good, bad_path};
    char err[1024] = "";
    outages_report_t rep;
    memset (&rep, 0x5a, sizeof rep);
    assert_int_equal (outages_import_geojson (s_conn, AREA, paths, 2, NULL, &rep, err, sizeof err),
                      -1);
    fprintf (stderr, "refused as expected: %s\n", err);
    assert_non_null (strstr (err, bad_path));
    if (want1)
        assert_non_null (strstr (err, want1));
    if (want2)
        assert_non_null (strstr (err, want2));
    assert_int_equal (PQtransactionStatus (s_conn), PQTRANS_IDLE);
    char *after = tables_state ();
    assert_non_null (after);
    assert_string_equal (before, after);
    free (before);
    free (after);
}

static void test_bowtie_refused (void **state)
{
    char *a = cust_box (2, 1, 3);
    /* A self-intersecting ring near Detroit: (-83.10, 42.30) to (-83.09,
     * 42.31) and back across. */
    const char *bow = "{\"type\": \"Polygon\", \"coordinates\": [[[-83.10, 42.30], [-83.09, 42.31], "
                      "[-83.09, 42.30], [-83.10, 42.31], [-83.10, 42.30]]]}";
    const char *g[] = {a, bow, NULL};
    char path[512];
    write_snapshot (path, sizeof path, "bow_20230825T0400Z.geojson", NULL, g);
    free (a);
    expect_refused (path, "feature 1", "Self-intersection");
}

static void test_malformed_coordinates_refused (void **state)
{
    const char *bad = "{\"type\": \"Polygon\", \"coordinates\": [[[-83.10, 42.30], [-83.09], "
                      "[-83.09, 42.31], [-83.10, 42.30]]]}";
    char *a = cust_box (2, 1, 3);
    const char *g[] = {a, a, bad, NULL};
    char path[512];
    write_snapshot (path, sizeof path, "coords_20230825T0400Z.geojson", NULL, g);
    free (a);
    expect_refused (path, "feature 2", "invalid GeoJSON geometry");
}

static void test_other_bad_files_refused (void **state)
{
    char path[512];
    char *a = cust_box (2, 1, 3);

    /* Truncated JSON: the parser's line is named. */
    snprintf (path, sizeof path, "%s/trunc_20230825T0400Z.geojson", s_dir);
    FILE *f = fopen (path, "w");
    fprintf (f, "{\"type\": \"FeatureCollection\",\n \"features\": [\n {\"type\": \"Feature\"");
    fclose (f);
    expect_refused (path, "line", NULL);

    /* A point is not an outage area. */
    const char *pt[] = {a, "{\"type\": \"Point\", \"coordinates\": [-83.1, 42.3]}", NULL};
    write_snapshot (path, sizeof path, "point_20230825T0400Z.geojson", NULL, pt);
    expect_refused (path, "feature 1", "Point");

    /* Projected coordinates passed off as GeoJSON. */
    char *utm = tu_query_text (s_ci, "SELECT ST_AsGeoJSON (ST_MakeEnvelope (330000, 4690000, "
                                     "330100, 4690100))");
    utm[strcspn (utm, "\n")] = '\0';
    const char *pr[] = {utm, NULL};
    write_snapshot (path, sizeof path, "utm_20230825T0400Z.geojson", NULL, pr);
    expect_refused (path, "feature 0", "longitude");
    free (utm);

    /* Latitude and longitude swapped: in range, but nowhere near the area
     * (issue 10). */
    const char *sw[] = {a, "{\"type\": \"Polygon\", \"coordinates\": [[[42.30, -83.10], "
                           "[42.31, -83.10], [42.31, -83.09], [42.30, -83.09], [42.30, -83.10]]]}",
                        NULL};
    write_snapshot (path, sizeof path, "swap_20230825T0400Z.geojson", NULL, sw);
    expect_refused (path, "feature 1", "are they swapped?");

    /* An empty ring. */
    const char *em[] = {a, "{\"type\": \"Polygon\", \"coordinates\": [[]]}", NULL};
    write_snapshot (path, sizeof path, "empty_20230825T0400Z.geojson", NULL, em);
    expect_refused (path, "feature 1", "empty");

    /* Two "timestamp" members: an error, not the last one winning. */
    snprintf (path, sizeof path, "%s/twice.geojson", s_dir);
    f = fopen (path, "w");
    fprintf (f, "{\"type\": \"FeatureCollection\", \"timestamp\": \"2023-08-25T05:00:00Z\", "
                "\"timestamp\": \"2023-08-25T06:00:00Z\", \"features\": []}");
    fclose (f);
    expect_refused (path, "duplicate object key", NULL);

    /* No time anywhere. */
    const char *g[] = {a, NULL};
    write_snapshot (path, sizeof path, "notime.geojson", NULL, g);
    expect_refused (path, "timestamp", NULL);

    /* A local time without a zone. */
    write_snapshot (path, sizeof path, "local.geojson", "\"2023-08-25T04:00:00\"", g);
    expect_refused (path, "RFC 3339", NULL);

    /* The same time as the good file of the same import. */
    write_snapshot (path, sizeof path, "dup.geojson", "\"2023-08-25T03:00:00Z\"", g);
    expect_refused (path, "also the time of", NULL);

    /* A CRS other than WGS 84. */
    snprintf (path, sizeof path, "%s/crs_20230825T0400Z.geojson", s_dir);
    f = fopen (path, "w");
    fprintf (f, "{\"type\": \"FeatureCollection\", \"crs\": {\"type\": \"name\", \"properties\": "
                "{\"name\": \"urn:ogc:def:crs:EPSG::3857\"}}, \"features\": []}");
    fclose (f);
    expect_refused (path, "3857", NULL);
    free (a);

    /* A missing file. */
    snprintf (path, sizeof path, "%s/absent_20230825T0400Z.geojson", s_dir);
    expect_refused (path, NULL, NULL);

    /* An area that is not stored. */
    char err[512];
    const char *one[1] = {s_paths[0]};
    assert_int_equal (outages_import_geojson (s_conn, "nowhere", one, 1, NULL, NULL, err,
                                              sizeof err),
                      -1);
    assert_non_null (strstr (err, "area nowhere is not stored"));
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_parse_time),
        cmocka_unit_test (test_import_counts_and_events),
        cmocka_unit_test (test_reimport_and_recurate),
        cmocka_unit_test (test_bowtie_refused),
        cmocka_unit_test (test_malformed_coordinates_refused),
        cmocka_unit_test (test_other_bad_files_refused),
    };
    int rc = cmocka_run_group_tests (tests, setup, teardown);
    for (size_t i = 0; i < s_n_paths; i++)
        free (s_paths[i]);
    free (s_paths);
    return rc;
}
