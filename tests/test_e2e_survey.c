/*
 * test_e2e_survey.c - the synthetic survey (synth_survey.h) through the real
 * programs and a real PostgreSQL/PostGIS, on the `tiny` area.
 *
 *   1. `resil synth survey` writes the same bytes twice; `resil import
 *      survey` of its CSV stores exactly the generator's points (computed
 *      here in-process): same responses, locations within a millimetre
 *      after the lon/lat round trip, each joined to the feeder of its
 *      nearest customer point as found here by a plain scan.
 *   2. A study on the synthetic area whose area holds an imported survey
 *      keeps that survey and compares against it.
 *   3. With no points on the area, `resil run` of a study on it stores the
 *      generator's points itself (bit for bit in the area's SRID, the same
 *      responses and feeders as the CSV import), finalizes one
 *      resil.survey_comparison row per configuration and kind whose Pearson
 *      equals PostgreSQL's corr() over resil.survey_feeders, and prints the
 *      comparison after the summary table; another study on the area
 *      stores nothing new.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>
#include <cmocka.h>

#include "synth.h"
#include "synth_survey.h"
#include "testdb.h"

#define AREA "synthetic-tiny-7"

static char s_db[128], s_ci[4096], s_dir[4096], s_out[1 << 16];
static synth_survey_t s_sv;
static area_t *s_area;
static char *s_import_feeders; /* point_id|feeder rows of the CSV import */

static int setup (void **state)
{
    (void) state;
    char err[512];
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-test-e2e-survey-%d", (int) getpid ());
    mkdir (s_dir, 0755);
    s_area = synth_area ("tiny", 7, err, sizeof err);
    if (!s_area || synth_survey_bundled (s_area, SYNTH_SURVEY_SEED, NULL, &s_sv, err,
                                         sizeof err) != 0) {
        fprintf (stderr, "setup: %s\n", err);
        return -1;
    }
    return tu_db_open ("resil_test_e2e_survey", s_db, sizeof s_db, s_ci, sizeof s_ci, NULL);
}

static int teardown (void **state)
{
    (void) state;
    tu_db_drop (s_db);
    synth_survey_free (&s_sv);
    area_destroy (&s_area);
    free (s_import_feeders);
    char cmd[4200];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    if (system (cmd) != 0)
        fprintf (stderr, "teardown: cannot remove %s\n", s_dir);
    return 0;
}

/* Runs `resil ARGS... --db TESTDB` (NULL-terminated), stdout into s_out;
 * returns the exit code, printing both streams when it is not 0. */
static int run_resil (const char *first, ...)
{
    char *argv[64];
    int n = 0;
    argv[n++] = "resil";
    va_list ap;
    va_start (ap, first);
    for (const char *a = first; a && n < 60; a = va_arg (ap, const char *))
        argv[n++] = tu_arg (a);
    va_end (ap);
    argv[n++] = "--db";
    argv[n++] = s_ci;
    argv[n] = NULL;
    char out[4200], log[4200];
    snprintf (out, sizeof out, "%s/out.txt", s_dir);
    snprintf (log, sizeof log, "%s/err.txt", s_dir);
    unlink (out);
    unlink (log);
    int rc = tu_wait (tu_spawn (argv, log, out), 300);
    char *o = tu_read_file (out);
    snprintf (s_out, sizeof s_out, "%s", o ? o : "");
    free (o);
    if (rc != 0) {
        fprintf (stderr, "resil %s: exit %d\nstdout:\n%s\n", first, rc, s_out);
        tu_dump_file (log);
    }
    return rc;
}

/* A study of the tiny area: power-only and coupled, 32 episodes. */
static void write_study (const char *name, char *path, size_t len)
{
    snprintf (path, len, "%s/%s.json", s_dir, name);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fprintf (f, "{\"name\": \"%s\", \"seed\": 5, \"episodes\": 32, \"unit_episodes\": 16,\n"
                " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 7},\n"
                " \"events\": [\"all\"],\n"
                " \"configs\": [{\"name\": \"reference\"},\n"
                "             {\"name\": \"coupled\", \"flood\": {\"enabled\": true}}]}\n",
             name);
    assert_int_equal (fclose (f), 0);
}

static long q_long (const char *fmt, ...) __attribute__ ((format (printf, 1, 2)));
static long q_long (const char *fmt, ...)
{
    char sql[2048];
    va_list ap;
    va_start (ap, fmt);
    vsnprintf (sql, sizeof sql, fmt, ap);
    va_end (ap);
    return tu_query_long (s_ci, sql);
}

/* The customer point nearest (x, y) by a plain scan, and its distance. */
static uint32_t nearest_customer (double x, double y, double *d)
{
    uint32_t best = 0;
    double bd = INFINITY;
    for (uint32_t k = 0; k < s_area->n_customers; k++) {
        double e = hypot (s_area->cust_x[k] - x, s_area->cust_y[k] - y);
        if (e < bd)
            bd = e, best = k;
    }
    *d = bd;
    return best;
}

/* Checks the area's stored points against the generator's: responses
 * exact, locations within tol metres, nearest customers as a plain scan
 * finds them (unless two are equally near). */
static void check_points (double tol)
{
    char *rows = tu_query_text (s_ci,
                                "SELECT point_id, response, ST_X (geom), ST_Y (geom), nearest_cust,"
                                " distance_m FROM resil.survey_points s JOIN resil.areas a"
                                " USING (area_id) WHERE a.name = '" AREA "' ORDER BY point_id");
    assert_non_null (rows);
    char *line = rows;
    for (uint32_t i = 0; i < s_sv.n; i++) {
        assert_non_null (line);
        long id = strtol (line, &line, 10);
        double r = strtod (line + 1, &line);
        double x = strtod (line + 1, &line), y = strtod (line + 1, &line);
        long cust = strtol (line + 1, &line, 10);
        double dist = strtod (line + 1, &line);
        assert_int_equal (id, i);
        assert_true (r == s_sv.response[i]);
        if (fabs (x - s_sv.x[i]) > tol || fabs (y - s_sv.y[i]) > tol)
            fail_msg ("point %u at (%.6f, %.6f), generated at (%.6f, %.6f)", i, x, y, s_sv.x[i],
                      s_sv.y[i]);
        double d;
        uint32_t k = nearest_customer (s_sv.x[i], s_sv.y[i], &d);
        assert_true ((uint32_t) cust == k || fabs (dist - d) < 1e-6);
        assert_true (fabs (dist - d) < tol + 1e-6);
        line = strchr (line, '\n');
        line = line ? line + 1 : NULL;
    }
    assert_true (line && *line == '\0');
    free (rows);
}

static void test_csv_round_trip (void **state)
{
    (void) state;
    char a[4200], b[4200];
    snprintf (a, sizeof a, "%s/a.csv", s_dir);
    snprintf (b, sizeof b, "%s/b.csv", s_dir);
    assert_int_equal (run_resil ("synth", "survey", "--preset", "tiny", "--seed", "7", "--out", a,
                                 "--store-area", NULL), 0);
    char want[64];
    snprintf (want, sizeof want, "respondents: %u\n", s_sv.n);
    assert_non_null (strstr (s_out, want));
    assert_non_null (strstr (s_out, "area_stored: " AREA));
    assert_int_equal (run_resil ("synth", "survey", "--preset", "tiny", "--out", b, NULL), 0);
    char *ta = tu_read_file (a), *tb = tu_read_file (b);
    assert_non_null (ta);
    assert_non_null (tb);
    assert_string_equal (ta, tb);
    assert_int_equal (strncmp (ta, "respondent,lon,lat,response\n", 28), 0);
    assert_int_equal (tu_count_in_file (a, "\n"), (int) s_sv.n + 1);
    free (ta);
    free (tb);
    /* Storing the area alone stores no survey. */
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_points"), 0);

    assert_int_equal (run_resil ("import", "survey", "--area", AREA, "--csv", a, NULL), 0);
    snprintf (want, sizeof want, "points: %u\n", s_sv.n);
    assert_non_null (strstr (s_out, want));
    assert_non_null (strstr (s_out, "coordinates: lon/lat"));
    check_points (1e-3);
    s_import_feeders = tu_query_text (s_ci, "SELECT point_id, feeder FROM resil.survey_points"
                                            " ORDER BY point_id");
    assert_non_null (s_import_feeders);
}

static void test_study_keeps_an_imported_survey (void **state)
{
    (void) state;
    char csv[4200], spec[4200];
    snprintf (csv, sizeof csv, "%s/own.csv", s_dir);
    FILE *f = fopen (csv, "w");
    assert_non_null (f);
    fprintf (f, "x,y,response\n");
    for (int i = 0; i < 3; i++)
        fprintf (f, "%.3f,%.3f,%d\n", s_area->cust_x[40 * i], s_area->cust_y[40 * i], 10 * i);
    assert_int_equal (fclose (f), 0);
    assert_int_equal (run_resil ("import", "survey", "--area", AREA, "--csv", csv, NULL), 0);
    write_study ("survey-keeps", spec, sizeof spec);
    assert_int_equal (run_resil ("run", "--workers", "1", "--quiet", spec, NULL), 0);
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_points"), 3);
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_points WHERE source = '%s'", csv),
                      3);
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_comparison c"
                              " JOIN resil.studies s USING (study_id)"
                              " WHERE s.name = 'survey-keeps' AND n_points = 3"), 3);
    assert_non_null (strstr (s_out, "\nsurvey comparison"));
}

static void test_study_stores_the_synthetic_survey (void **state)
{
    (void) state;
    char spec[4200];
    assert_int_equal (tu_exec (s_ci, "DELETE FROM resil.survey_points"), 0);
    write_study ("survey-stores", spec, sizeof spec);
    assert_int_equal (run_resil ("run", "--workers", "1", "--quiet", spec, NULL), 0);

    /* The generator's points, in the area's SRID as generated. */
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_points"), (long) s_sv.n);
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_points"
                              " WHERE source LIKE 'synthetic survey%%'"), (long) s_sv.n);
    check_points (0.0);
    char *feeders = tu_query_text (s_ci, "SELECT point_id, feeder FROM resil.survey_points"
                                         " ORDER BY point_id");
    assert_non_null (feeders);
    assert_string_equal (feeders, s_import_feeders);
    free (feeders);

    /* One comparison row per configuration and kind, every point joined. */
    const char *sid = "(SELECT study_id FROM resil.studies WHERE name = 'survey-stores')";
    char *rows = NULL;
    char sql[1024];
    snprintf (sql, sizeof sql, "SELECT config, kind, n_points, n_joined, coverage FROM"
              " resil.v_survey_comparison WHERE study_id = %s ORDER BY config_idx, kind", sid);
    rows = tu_query_text (s_ci, sql);
    assert_non_null (rows);
    char want[512];
    snprintf (want, sizeof want, "reference|outage|%u|%u|1\ncoupled|flood|%u|%u|1\n"
              "coupled|outage|%u|%u|1\n", s_sv.n, s_sv.n, s_sv.n, s_sv.n, s_sv.n, s_sv.n);
    assert_string_equal (rows, want);
    free (rows);
    /* Pearson is PostgreSQL's corr () over the per-feeder table. */
    assert_int_equal (q_long ("SELECT count (*) FROM resil.survey_comparison c JOIN"
                              " (SELECT config_idx, kind, corr (survey_rate, simulated) AS r"
                              "  FROM resil.survey_feeders WHERE study_id = %s GROUP BY 1, 2) f"
                              " USING (config_idx, kind) WHERE c.study_id = %s"
                              " AND abs (c.pearson - f.r) < 1e-9", sid, sid), 3);
    assert_non_null (strstr (s_out, "\nsurvey comparison (MODEL.md 8)"));
    assert_non_null (strstr (s_out, "\nreference      outage"));

    /* Another study on the area: the points left as they are. */
    char *before = tu_query_text (s_ci, "SELECT count (*), max (imported_at) FROM"
                                        " resil.survey_points");
    write_study ("survey-again", spec, sizeof spec);
    assert_int_equal (run_resil ("run", "--workers", "1", "--quiet", spec, NULL), 0);
    char *after = tu_query_text (s_ci, "SELECT count (*), max (imported_at) FROM"
                                       " resil.survey_points");
    assert_non_null (before);
    assert_non_null (after);
    assert_string_equal (before, after);
    free (before);
    free (after);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_csv_round_trip),
        cmocka_unit_test (test_study_keeps_an_imported_survey),
        cmocka_unit_test (test_study_stores_the_synthetic_survey),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
