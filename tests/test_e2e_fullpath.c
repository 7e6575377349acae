/*
 * test_e2e_fullpath.c - issue 3's user path end to end with the real
 * programs, the commands docs/import.md documents, on a fresh
 * PostgreSQL/PostGIS database:
 *   1. `resil import opendss` EPRI J1 (UTM 17N, US survey feet);
 *   2. `resil import swmm` the pump-control model (feet), shifted here so
 *      that its centre lies on the centre of J1's buses;
 *   3. `resil import outages --min-feeders 1` on hourly GeoJSON snapshots
 *      written here (lon/lat, PostGIS ST_Transform of buffers around the
 *      customers a storm band has reached): J1 is one feeder, so MODEL.md's
 *      two-feeder candidate rule needs --min-feeders 1; one 8-hour event is
 *      curated, with hourly counts equal to an independent ST_Intersects
 *      count of the customers in each snapshot;
 *   4. `resil import weather --field gust` on one GRIB2 file per hour
 *      (regular lat/lon grid over J1, a gust front), first with a window
 *      starting after the observed series (refused, both windows named,
 *      nothing stored), then with one starting two hours before it;
 *   5. a study on {"generator": "database", "name": "j1"} with the curated
 *      event, a reference and a coupled configuration, through
 *      resil-broker, two resil-worker processes and resil-collector.
 * What must hold: every program exits 0; the stored event carries the
 * observed series on the weather clock (two leading zeros); the summaries
 * hold the observed metrics of the snapshots and ratio = mean / observed
 * with hits that follow their definitions; the flood tables hold every
 * coupled episode; the coupled configuration's power episodes are the
 * reference's (common random numbers); and everything equals a one-worker
 * run on a second database built by the same commands.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>
#include <time.h>
#include <cmocka.h>

#include <eccodes.h>

#include "testutil.h"

#define EPISODES 48
#define OBS_HOURS 8   /* snapshot hours with outages: 14Z-21Z */
#define WX_HOURS 12   /* weather 12Z-23Z */
#define WX_LEAD 2     /* weather hours before the observed series */

static char s_dir[4096];

static const char *Q_SAME[] = {
    "SELECT event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory "
    "FROM resil.episodes ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, metric, n, mean, sd, p05, p50, p95, observed, ratio, "
    "strict_hit, pragmatic_hit FROM resil.summaries ORDER BY 1, 2, 3",
    "SELECT event_idx, name, start_time, n_hours, n_patches, wind_typed, observed, obs_peak, "
    "obs_duration, obs_auc FROM resil.events ORDER BY 1",
    "SELECT event_idx, config_idx, episode, cust_peak, persistence_h, cust_auc, area_peak_m2, "
    "area_auc_m2h, peak_hour, flooded_customers FROM resil.flood_episodes ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, decile, n, power_auc_min, power_auc_max, p_any_cust, "
    "p_any_area, mean_cust_auc, mean_cust_peak FROM resil.flood_deciles ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, n, n_any_cust, share_any_cust, n_any_area, share_any_area, "
    "mean_cust_auc, pos_mean_cust_peak, pos_median_cust_peak, pos_p95_cust_peak "
    "FROM resil.flood_overall ORDER BY 1, 2",
    "SELECT study_id FROM resil.studies",
};

/* ---- processes ------------------------------------------------------- */

/* Runs a program to completion; its stdout lands in <tag>.out, stderr in
 * <tag>.log. Returns its exit status. */
static int run_logged (char *const argv[], const char *tag)
{
    char log[4200], out[4200];
    snprintf (log, sizeof log, "%s/%s.log", s_dir, tag);
    snprintf (out, sizeof out, "%s/%s.out", s_dir, tag);
    unlink (log);
    unlink (out);
    pid_t pid = tu_spawn (argv, log, out);
    return tu_wait (pid, 300);
}

static char *tag_file (const char *tag, const char *ext)
{
    char path[4200];
    snprintf (path, sizeof path, "%s/%s.%s", s_dir, tag, ext);
    return tu_read_file (path);
}

/* Runs a program that must succeed; on failure shows its output. */
static void run_ok (char *const argv[], const char *tag)
{
    int rc = run_logged (argv, tag);
    if (rc != 0) {
        char path[4200];
        snprintf (path, sizeof path, "%s/%s.out", s_dir, tag);
        tu_dump_file (path);
        snprintf (path, sizeof path, "%s/%s.log", s_dir, tag);
        tu_dump_file (path);
    }
    assert_int_equal (rc, 0);
}

/* The value of a "key: value" line of a tag's stdout, as a number. */
static double out_num (const char *tag, const char *key)
{
    char *t = tag_file (tag, "out");
    assert_non_null (t);
    char want[128];
    snprintf (want, sizeof want, "\n%s: ", key);
    char *p = strstr (t, want);
    if (!p)
        fail_msg ("%s.out has no %s line", tag, key);
    double v = strtod (p + strlen (want), NULL);
    free (t);
    return v;
}

typedef struct {
    pid_t broker, collector, workers[2];
    char broker_ep[64], collector_ep[64], log[4200];
} pipeline_t;

static void pipeline_run (const char *ci, const char *spec, int n, const char *tag)
{
    pipeline_t p;
    memset (&p, 0, sizeof p);
    snprintf (p.broker_ep, sizeof p.broker_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p.collector_ep, sizeof p.collector_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p.log, sizeof p.log, "%s/%s.log", s_dir, tag);
    unlink (p.log);
    char minw[8];
    snprintf (minw, sizeof minw, "%d", n);
    /* --min-workers: the broker holds units until every worker joined, so
     * that both workers take part. */
    char *bargv[] = {"resil-broker", "--db", tu_arg (ci), "--bind", p.broker_ep, "--lease", "30",
                     "--heartbeat", tu_heartbeat (), "--quiet", "--min-workers", minw, tu_arg (spec), NULL};
    p.broker = tu_spawn (bargv, p.log, NULL);
    char *cargv[] = {"resil-collector", "--broker", p.broker_ep, "--bind", p.collector_ep,
                     "--db", tu_arg (ci), "--heartbeat", tu_heartbeat (), NULL};
    p.collector = tu_spawn (cargv, p.log, NULL);
    for (int i = 0; i < n; i++) {
        char name[16];
        snprintf (name, sizeof name, "w%d", i);
        char *wargv[] = {"resil-worker", "--broker", p.broker_ep, "--name", name,
                         "--heartbeat", tu_heartbeat (), NULL};
        p.workers[i] = tu_spawn (wargv, p.log, NULL);
    }
    int rc = tu_wait (p.broker, 600);
    int crc = tu_wait (p.collector, 60), wrc = 0;
    for (int i = 0; i < n; i++) {
        int r = tu_wait (p.workers[i], 60);
        if (r != 0)
            wrc = r;
    }
    if (rc || crc || wrc) {
        tu_dump_file (p.log);
        fprintf (stderr, "broker %d collector %d worker %d\n", rc, crc, wrc);
    }
    assert_int_equal (rc, 0);
    assert_int_equal (crc, 0);
    assert_int_equal (wrc, 0);
}

/* ---- queries --------------------------------------------------------- */

/* One text value of a query with one text parameter; caller frees. */
static char *query1 (const char *ci, const char *sql, const char *param)
{
    PGconn *c = PQconnectdb (ci);
    assert_int_equal (PQstatus (c), CONNECTION_OK);
    const char *p[1] = {param};
    PGresult *r = PQexecParams (c, sql, param ? 1 : 0, NULL, p, NULL, NULL, 0);
    if (PQresultStatus (r) != PGRES_TUPLES_OK || PQntuples (r) != 1)
        fail_msg ("%s: %s", sql, PQresultErrorMessage (r));
    char *v = strdup (PQgetisnull (r, 0, 0) ? "" : PQgetvalue (r, 0, 0));
    PQclear (r);
    PQfinish (c);
    return v;
}

static double query_num (const char *ci, const char *sql, const char *param)
{
    char *v = query1 (ci, sql, param);
    double d = strtod (v, NULL);
    free (v);
    return d;
}

static void assert_same (const char *a_ci, const char *b_ci, const char *sql)
{
    char *a = tu_query_text (a_ci, sql), *b = tu_query_text (b_ci, sql);
    assert_non_null (a);
    assert_non_null (b);
    assert_true (strlen (a) > 0);
    if (strcmp (a, b) != 0)
        fprintf (stderr, "differs between the two-worker and one-worker runs: %s\n", sql);
    assert_string_equal (a, b);
    free (a);
    free (b);
}

/* ---- inputs ---------------------------------------------------------- */

/* tests/data; ctest sets RESIL_DATA_DIR. */
static const char *data_dir (void)
{
    const char *s = getenv ("RESIL_DATA_DIR");
    if (!s || !*s)
        fail_msg ("RESIL_DATA_DIR is not set: run the test through ctest");
    return s;
}

/* The centre of a SWMM model's [COORDINATES], in its own units. */
static void swmm_centre (const char *path, double *cx, double *cy)
{
    FILE *f = fopen (path, "r");
    assert_non_null (f);
    char line[1024];
    int in = 0;
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    while (fgets (line, sizeof line, f)) {
        if (line[0] == '[') {
            in = strncmp (line, "[COORDINATES]", 13) == 0;
            continue;
        }
        char name[256];
        double x, y;
        if (in && line[0] != ';' && sscanf (line, "%255s %lf %lf", name, &x, &y) == 3) {
            x0 = fmin (x0, x), x1 = fmax (x1, x);
            y0 = fmin (y0, y), y1 = fmax (y1, y);
        }
    }
    fclose (f);
    assert_true (x0 <= x1 && y0 <= y1);
    *cx = (x0 + x1) / 2;
    *cy = (y0 + y1) / 2;
}

static void write_text (const char *path, const char *text)
{
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fputs (text, f);
    fclose (f);
}

/* The storm's outage reach in hour h of the snapshots (14Z + h): the share
 * of J1's west-east extent, from its west edge, whose customers are out.
 * Rises, peaks in hour 3, recedes; 0 in hour OBS_HOURS (all restored). */
static const double REACH[OBS_HOURS + 1] = {0.25, 0.4, 0.6, 0.8, 0.65, 0.5, 0.35, 0.25, 0};

/* Writes the snapshots (one per hour, 14Z-22Z) into dir and returns the
 * customers out in each, counted independently of the importer: premises
 * on a feeder whose point meets the snapshot's polygon. */
static void write_snapshots (const char *ci, char paths[][4200], long *out)
{
    for (int h = 0; h <= OBS_HOURS; h++) {
        snprintf (paths[h], 4200, "%s/j1_20240601T%02d00Z.geojson", s_dir, 14 + h);
        char reach[32];
        snprintf (reach, sizeof reach, "%.3f", REACH[h]);
        if (REACH[h] == 0) {
            write_text (paths[h], "{\"type\": \"FeatureCollection\", \"features\": []}");
            out[h] = 0;
            continue;
        }
        /* Buffers of 40 m around the reached customers, merged, in lon/lat. */
        char *geo = query1 (
            ci,
            "WITH e AS (SELECT ST_XMin (ST_Extent (geom)) x0, ST_XMax (ST_Extent (geom)) x1 "
            "FROM resil.customers c JOIN resil.areas a USING (area_id) WHERE a.name = 'j1') "
            "SELECT ST_AsGeoJSON (ST_Transform (ST_Union (ST_Buffer (c.geom, 40, "
            "'quad_segs=2')), 4326), 9) FROM resil.customers c JOIN resil.areas a "
            "USING (area_id), e WHERE a.name = 'j1' AND ST_X (c.geom) <= "
            "e.x0 + $1::float8 * (e.x1 - e.x0)",
            reach);
        assert_true (strlen (geo) > 10);
        size_t len = strlen (geo) + 256;
        char *text = malloc (len);
        snprintf (text, len,
                  "{\"type\": \"FeatureCollection\", \"timestamp\": \"2024-06-01T%02d:10:00Z\", "
                  "\"features\": [{\"type\": \"Feature\", \"properties\": {}, \"geometry\": "
                  "%s}]}",
                  14 + h, geo);
        write_text (paths[h], text);
        free (text);
        out[h] = (long) query_num (
            ci,
            "SELECT sum (c.customers) FROM resil.customers c JOIN resil.areas a "
            "USING (area_id) WHERE a.name = 'j1' AND c.feeder IS NOT NULL AND ST_Intersects "
            "(c.geom, ST_Transform (ST_SetSRID (ST_GeomFromGeoJSON ($1), 4326), a.srid))",
            geo);
        free (geo);
    }
}

/* J1's patches in lon/lat, with a margin of 0.05 degrees. */
static void j1_lonlat_box (const char *ci, double *lo0, double *la0, double *lo1, double *la1)
{
    char *t = query1 (ci,
                      "SELECT concat_ws (' ', ST_XMin (b), ST_YMin (b), ST_XMax (b), ST_YMax (b)) "
                      "FROM (SELECT ST_Extent (ST_Transform (p.geom, 4326)) b FROM resil.patches p "
                      "JOIN resil.areas a USING (area_id) WHERE a.name = 'j1') s",
                      NULL);
    assert_int_equal (sscanf (t, "%lf %lf %lf %lf", lo0, la0, lo1, la1), 4);
    free (t);
    *lo0 -= 0.05, *la0 -= 0.05, *lo1 += 0.05, *la1 += 0.05;
}

/* One GRIB2 file per hour of the window (12Z + h), field gust on a regular
 * 0.01-degree lat/lon grid over J1: a front crossing west to east between
 * hours 2 and 7, 34 m/s at its line, falling off over 0.03 degrees, on a
 * background of 7 m/s. Returns the files in paths. */
static void write_grib (const char *ci, char paths[][4200])
{
    double lo0, la0, lo1, la1;
    j1_lonlat_box (ci, &lo0, &la0, &lo1, &la1);
    const double d = 0.01;
    long ni = (long) ceil ((lo1 - lo0) / d) + 1, nj = (long) ceil ((la1 - la0) / d) + 1;
    double *vals = malloc ((size_t) (ni * nj) * sizeof *vals);
    assert_non_null (vals);
    for (int h = 0; h < WX_HOURS; h++) {
        double front = lo0 + (lo1 - lo0) * (h - 2 + 0.5) / 6.0;
        /* The sample scans north to south, west to east. */
        for (long j = 0; j < nj; j++)
            for (long i = 0; i < ni; i++) {
                double lon = lo0 + d * (double) i;
                vals[j * ni + i] = 7.0 + 27.0 * exp (-fabs (lon - front) / 0.03);
            }
        codes_handle *g = codes_grib_handle_new_from_samples (NULL, "regular_ll_sfc_grib2");
        assert_non_null (g);
        assert_int_equal (codes_set_long (g, "Ni", ni), 0);
        assert_int_equal (codes_set_long (g, "Nj", nj), 0);
        assert_int_equal (codes_set_double (g, "latitudeOfFirstGridPointInDegrees",
                                            la0 + d * (double) (nj - 1)), 0);
        assert_int_equal (codes_set_double (g, "longitudeOfFirstGridPointInDegrees", 360 + lo0),
                          0);
        assert_int_equal (codes_set_double (g, "latitudeOfLastGridPointInDegrees", la0), 0);
        assert_int_equal (codes_set_double (g, "longitudeOfLastGridPointInDegrees",
                                            360 + lo0 + d * (double) (ni - 1)), 0);
        assert_int_equal (codes_set_double (g, "iDirectionIncrementInDegrees", d), 0);
        assert_int_equal (codes_set_double (g, "jDirectionIncrementInDegrees", d), 0);
        size_t len = 4;
        assert_int_equal (codes_set_string (g, "shortName", "gust", &len), 0);
        assert_int_equal (codes_set_long (g, "dataDate", 20240601), 0);
        assert_int_equal (codes_set_long (g, "dataTime", (12 + h) * 100L), 0);
        assert_int_equal (codes_set_long (g, "indicatorOfUnitOfTimeRange", 1), 0);
        assert_int_equal (codes_set_long (g, "forecastTime", 0), 0);
        assert_int_equal (codes_set_double_array (g, "values", vals, (size_t) (ni * nj)), 0);
        snprintf (paths[h], 4200, "%s/hrrr.t%02dz.gust.grib2", s_dir, 12 + h);
        assert_int_equal (codes_write_message (g, paths[h], "w"), 0);
        codes_handle_delete (g);
    }
    free (vals);
}

/* ---- the path -------------------------------------------------------- */

typedef struct {
    char event[64];
    long out[OBS_HOURS + 1]; /* independent counts of the snapshots */
} imported_t;

/* Every import of the path into the database at ci, as a user types them. */
static void import_all (const char *ci, const char *tag, imported_t *imp)
{
    char t[64], master[4200], inp[4200];
    snprintf (master, sizeof master, "%s/opendss/epri-j1/Master_noPV.dss", data_dir ());
    snprintf (t, sizeof t, "%s-opendss", tag);
    char *a1[] = {"resil", "import", "opendss", "--name", "j1", "--srid", "32617",
                  "--coord-unit", "us-ft", master, "--db", tu_arg (ci), NULL};
    run_ok (a1, t);
    assert_int_equal ((long) out_num (t, "feeders"), 1);

    /* The sewer's centre onto the centre of J1's buses. */
    snprintf (inp, sizeof inp, "%s/swmm/pump-control/Pump_Control_Model.inp", data_dir ());
    double sx, sy;
    swmm_centre (inp, &sx, &sy);
    char *jc = query1 (ci,
                       "SELECT concat_ws (',', (ST_XMin (b) + ST_XMax (b)) / 2, "
                       "(ST_YMin (b) + ST_YMax (b)) / 2) FROM (SELECT ST_Extent (n.geom) b "
                       "FROM resil.nodes n JOIN resil.areas a USING (area_id) "
                       "WHERE a.name = 'j1') s",
                       NULL);
    double jx = strtod (jc, NULL), jy = strtod (strchr (jc, ',') + 1, NULL);
    free (jc);
    char offset[128];
    snprintf (offset, sizeof offset, "%.3f,%.3f", jx - sx * 0.3048, jy - sy * 0.3048);
    snprintf (t, sizeof t, "%s-swmm", tag);
    char *a2[] = {"resil", "import", "swmm", "--area", "j1", "--coord-unit", "ft", "--offset",
                  offset, "--max-pump-distance", "5000", inp, "--db", tu_arg (ci), NULL};
    run_ok (a2, t);
    assert_true (out_num (t, "stored_pumps") >= 1);
    assert_int_equal ((long) out_num (t, "pumps_unmapped"), 0);

    /* Outage snapshots over J1's customers, curated on one feeder. */
    char snaps[OBS_HOURS + 1][4200];
    write_snapshots (ci, snaps, imp->out);
    snprintf (t, sizeof t, "%s-outages", tag);
    char *a3[OBS_HOURS + 12] = {"resil", "import", "outages", "--area", "j1", "--min-feeders",
                                "1", "--db", tu_arg (ci)};
    int k = 9;
    for (int h = 0; h <= OBS_HOURS; h++)
        a3[k++] = snaps[h];
    a3[k] = NULL;
    run_ok (a3, t);
    assert_int_equal ((long) out_num (t, "events"), 1);
    char *o = tag_file (t, "out");
    char *ev = strstr (o, "\nevent: ");
    assert_non_null (ev);
    snprintf (imp->event, sizeof imp->event, "%.*s", (int) strcspn (ev + 8, " \n"), ev + 8);
    free (o);
    assert_string_equal (imp->event, "j1-obs-20240601T14Z");
    char want[512];
    int n = snprintf (want, sizeof want, "{");
    for (int h = 0; h < OBS_HOURS; h++) {
        /* A candidate hour needs more than 5 % of J1's customers out. */
        assert_true (imp->out[h] > 0);
        n += snprintf (want + n, sizeof want - (size_t) n, h ? ",%ld" : "%ld", imp->out[h]);
    }
    snprintf (want + n, sizeof want - (size_t) n, "}");
    char *got = query1 (ci, "SELECT observed::text FROM resil.catalogue_events WHERE name = $1",
                        imp->event);
    assert_string_equal (got, want);
    free (got);

    /* Weather: a window starting after the observed series is refused
     * with both windows named, and nothing is stored. */
    char grib[WX_HOURS][4200];
    write_grib (ci, grib);
    snprintf (t, sizeof t, "%s-weather-late", tag);
    char *a4[WX_HOURS + 16] = {"resil", "import", "weather", "--area", "j1", "--event",
                               imp->event, "--start", "2024-06-01T15Z", "--hours", "9",
                               "--field", "gust", "--db", tu_arg (ci)};
    k = 15;
    for (int h = 3; h < WX_HOURS; h++)
        a4[k++] = grib[h];
    a4[k] = NULL;
    assert_int_equal (run_logged (a4, t), 1);
    char *log = tag_file (t, "log");
    assert_non_null (log);
    if (!strstr (log, "2024-06-01T15:00Z, 9 h") || !strstr (log, "2024-06-01T14:00Z, 8 h"))
        fail_msg ("the refusal does not name both windows: %s", log);
    free (log);
    assert_int_equal (tu_query_long (ci, "SELECT count(*) FROM resil.catalogue_events "
                                         "WHERE gust IS NOT NULL"), 0);

    /* The window from 12Z, two hours before the observed series. */
    snprintf (t, sizeof t, "%s-weather", tag);
    char *a5[WX_HOURS + 16] = {"resil", "import", "weather", "--area", "j1", "--event",
                               imp->event, "--start", "2024-06-01T12Z", "--hours", "12",
                               "--field", "gust", "--db", tu_arg (ci)};
    k = 15;
    for (int h = 0; h < WX_HOURS; h++)
        a5[k++] = grib[h];
    a5[k] = NULL;
    run_ok (a5, t);
    assert_int_equal ((long) out_num (t, "hours"), WX_HOURS);
    assert_int_equal ((long) out_num (t, "observed_hours"), WX_HOURS);
    assert_true (out_num (t, "gust_max") >= 25);
    char *typed = tag_file (t, "out");
    assert_non_null (strstr (typed, "\nwind_typed: yes\n"));
    free (typed);
}

static void write_spec (const char *event, char *path, size_t len)
{
    snprintf (path, len, "%s/j1-fullpath.json", s_dir);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fprintf (f,
             "{\"name\": \"j1-fullpath\", \"seed\": 23, \"episodes\": %d, \"unit_episodes\": 8,\n"
             " \"area\": {\"generator\": \"database\", \"name\": \"j1\"},\n"
             " \"events\": [\"%s\"],\n"
             " \"configs\": [{\"name\": \"reference\", \"fragility_factor\": 1.2, \"crews\": 3},\n"
             "             {\"name\": \"coupled\", \"fragility_factor\": 1.2, \"crews\": 3,\n"
             "              \"flood\": {\"enabled\": true}}]}\n",
             EPISODES, event);
    fclose (f);
}

static void test_fullpath_two_workers_equal_one (void **state)
{
    (void) state;
    char db2[64], db1[64], ci2[4096], ci1[4096], spec[4200];
    assert_int_equal (tu_db_create ("resil_e2e_full2", db2, sizeof db2, ci2, sizeof ci2), 0);
    assert_int_equal (tu_db_create ("resil_e2e_full1", db1, sizeof db1, ci1, sizeof ci1), 0);
    imported_t i2, i1;
    import_all (ci2, "two", &i2);
    import_all (ci1, "one", &i1);
    assert_string_equal (i2.event, i1.event);
    assert_memory_equal (i2.out, i1.out, sizeof i2.out);

    write_spec (i2.event, spec, sizeof spec);
    pipeline_run (ci2, spec, 2, "pipeline-two");
    pipeline_run (ci1, spec, 1, "pipeline-one");

    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes"), 2 * EPISODES);
    assert_int_equal (tu_query_long (ci2, "SELECT count(DISTINCT worker) FROM resil.episodes"), 2);
    assert_true (tu_query_long (ci2, "SELECT sum(n_failed) FROM resil.episodes") > 0);

    /* The stored event: the weather window, and the observed series on its
     * clock: WX_LEAD zeros, the snapshot counts, zeros to the window end. */
    char want[512];
    int n = snprintf (want, sizeof want, "2024-06-01 12:00:00+00|%d|{", WX_HOURS);
    for (int h = 0; h < WX_HOURS; h++) {
        long v = h >= WX_LEAD && h - WX_LEAD < OBS_HOURS ? i2.out[h - WX_LEAD] : 0;
        n += snprintf (want + n, sizeof want - (size_t) n, h ? ",%ld" : "%ld", v);
    }
    snprintf (want + n, sizeof want - (size_t) n, "}|t\n");
    char *ev = tu_query_text (ci2, "SELECT start_time AT TIME ZONE 'UTC' || '+00', n_hours, "
                                   "observed, wind_typed FROM resil.events");
    assert_non_null (ev);
    assert_string_equal (ev, want);
    free (ev);

    /* Observed metrics of the snapshots (MODEL.md section 6 on hourly
     * counts: peak = max, duration = hours from the first to the last hour
     * with customers out, AUC = sum) in every summary, with their ratio and
     * hits as MODEL.md section 8 defines them. */
    double peak = 0, auc = 0;
    for (int h = 0; h < OBS_HOURS; h++) {
        peak = fmax (peak, (double) i2.out[h]);
        auc += (double) i2.out[h];
    }
    const char *metric[3] = {"peak", "duration", "auc"};
    const double obs[3] = {peak, OBS_HOURS, auc};
    for (int m = 0; m < 3; m++)
        for (int c = 0; c < 2; c++) {
            char sql[512];
            snprintf (sql, sizeof sql,
                      "SELECT concat_ws (' ', observed, ratio, mean, p05, p95, strict_hit::int, "
                      "pragmatic_hit::int) FROM resil.summaries WHERE config_idx = %d AND "
                      "metric = '%s'", c, metric[m]);
            char *row = query1 (ci2, sql, NULL);
            double o, r, mean, p05, p95;
            int sh, ph;
            if (sscanf (row, "%lf %lf %lf %lf %lf %d %d", &o, &r, &mean, &p05, &p95, &sh, &ph) != 7)
                fail_msg ("summary %s config %d: %s", metric[m], c, row);
            free (row);
            assert_true (o == obs[m]);
            assert_true (fabs (r - mean / o) <= 1e-9 * fmax (1, fabs (r)));
            assert_int_equal (sh, o >= p05 && o <= p95);
            assert_int_equal (ph, r >= 0.5 && r <= 2);
        }

    /* Flood tables: one row per coupled episode and none for the
     * reference; ten deciles covering every coupled episode; the overall
     * row. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_episodes "
                                          "WHERE config_idx = 1"), EPISODES);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_episodes "
                                          "WHERE config_idx <> 1"), 0);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_deciles"), 10);
    assert_int_equal (tu_query_long (ci2, "SELECT sum(n) FROM resil.flood_deciles"), EPISODES);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_overall"), 1);
    fprintf (stderr, "flood-positive episodes: %ld of %d\n",
             tu_query_long (ci2, "SELECT count(*) FROM resil.flood_episodes WHERE cust_peak > 0 "
                                 "OR area_peak_m2 > 0"), EPISODES);

    /* Common random numbers: the coupled power episodes are the reference's. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes r "
                                          "JOIN resil.episodes c USING (study_id, event_idx, "
                                          "episode) WHERE r.config_idx = 0 AND c.config_idx = 1 "
                                          "AND (r.peak, r.duration, r.auc, r.n_failed, "
                                          "r.trajectory) IS DISTINCT FROM (c.peak, c.duration, "
                                          "c.auc, c.n_failed, c.trajectory)"),
                      0);

    for (size_t i = 0; i < sizeof Q_SAME / sizeof Q_SAME[0]; i++)
        assert_same (ci2, ci1, Q_SAME[i]);
    tu_db_drop (db2);
    tu_db_drop (db1);
}

int main (void)
{
    if (!getenv ("RESIL_BIN_DIR")) {
        fprintf (stderr, "RESIL_BIN_DIR must be set (ctest sets it)\n");
        return 1;
    }
    tu_base_conninfo ();
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-test-e2e-fullpath-%d", (int) getpid ());
    mkdir (s_dir, 0755);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_fullpath_two_workers_equal_one),
    };
    int rc = cmocka_run_group_tests (tests, NULL, NULL);
    if (rc == 0) {
        char cmd[4200];
        snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
        if (system (cmd) != 0)
            fprintf (stderr, "cannot remove %s\n", s_dir);
    }
    return rc;
}
