/*
 * test_e2e_import.c - a study on an imported feeder end to end: EPRI J1 is
 * imported with `resil import opendss` (UTM 17N, US survey feet), a gust
 * front written here as CSV becomes its event with `resil import weather`,
 * and a spec on {"generator": "database", "name": "j1"} runs through
 * resil-broker, two resil-worker processes and resil-collector over tcp on
 * loopback. The episodes and summaries equal those of a one-worker run of
 * the same study on a second database with the same imports, bit for bit;
 * the front is strong enough that components fail. A spec naming an event
 * with no weather, or an area that is not stored, is refused (exit 1)
 * before anything is written.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>
#include <cmocka.h>

#include "testutil.h"

static char s_dir[4096];

typedef struct {
    pid_t broker, collector, workers[2];
    int n_workers;
    char broker_ep[64], collector_ep[64], log[4200];
} pipeline_t;

static int run_logged (char *const argv[], const char *tag)
{
    char log[4200], out[4200];
    snprintf (log, sizeof log, "%s/%s.log", s_dir, tag);
    snprintf (out, sizeof out, "%s/%s.out", s_dir, tag);
    pid_t pid = tu_spawn (argv, log, out);
    int rc = tu_wait (pid, 300);
    if (rc != 0) {
        tu_dump_file (out);
        tu_dump_file (log);
    }
    return rc;
}

/* Imports J1 and the gust front into the database at ci. */
static void import_j1 (const char *ci, const char *csv)
{
    const char *data = getenv ("RESIL_DATA_DIR");
    if (!data || !*data)
        fail_msg ("RESIL_DATA_DIR is not set: run the test through ctest");
    char master[4200];
    snprintf (master, sizeof master, "%s/opendss/epri-j1/Master_noPV.dss", data);
    char *a1[] = {"resil", "import", "opendss", "--name", "j1", "--srid", "32617",
                  "--coord-unit", "us-ft", master, "--db", tu_arg (ci), NULL};
    assert_int_equal (run_logged (a1, "import-opendss"), 0);
    if (csv) {
        char *a2[] = {"resil", "import", "weather", "--area", "j1", "--event", "front",
                      "--start", "2024-06-01T12Z", "--hours", "6", "--csv", tu_arg (csv),
                      "--db", tu_arg (ci), NULL};
        assert_int_equal (run_logged (a2, "import-weather"), 0);
    }
}

/* A gust front crossing the patches west to east: 32 m/s at its line,
 * falling off over 3 km, 8 m/s background. */
static void write_front (const char *ci, char *path, size_t len)
{
    char *boxes = tu_query_text (ci, "SELECT patch_id, (ST_XMin (geom) + ST_XMax (geom)) / 2 "
                                     "FROM resil.patches ORDER BY patch_id");
    char *ext = tu_query_text (ci, "SELECT min (ST_XMin (geom)), max (ST_XMax (geom)) "
                                   "FROM resil.patches");
    assert_non_null (boxes);
    assert_non_null (ext);
    double x0 = strtod (ext, NULL), x1 = strtod (strchr (ext, '|') + 1, NULL);
    snprintf (path, len, "%s/front.csv", s_dir);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fprintf (f, "patch,hour,gust\n");
    for (int h = 0; h < 6; h++) {
        double front = x0 + (x1 - x0) * (h + 0.5) / 6.0;
        char *copy = strdup (boxes);
        for (char *l = strtok (copy, "\n"); l; l = strtok (NULL, "\n")) {
            int p = atoi (l);
            double cx = strtod (strchr (l, '|') + 1, NULL);
            double g = 8.0 + 24.0 * exp (-fabs (cx - front) / 3000.0);
            fprintf (f, "%d,%d,%.3f\n", p, h, g);
        }
        free (copy);
    }
    fclose (f);
    free (boxes);
    free (ext);
}

static void write_spec (const char *name, const char *area, const char *event, char *path,
                        size_t len)
{
    snprintf (path, len, "%s/%s.json", s_dir, name);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fprintf (f,
             "{\"name\": \"%s\", \"seed\": 11, \"episodes\": 40, \"unit_episodes\": 10,\n"
             " \"area\": {\"generator\": \"database\", \"name\": \"%s\"},\n"
             " \"events\": [\"%s\"],\n"
             " \"configs\": [{\"name\": \"reference\", \"fragility_factor\": 1.2, \"crews\": 3},\n"
             "             {\"name\": \"random\", \"fragility_factor\": 1.2, \"crews\": 3,"
             " \"policy\": \"random\"}]}\n",
             name, area, event);
    fclose (f);
}

static void pipeline_run (pipeline_t *p, const char *ci, const char *spec, int n, const char *tag)
{
    memset (p, 0, sizeof *p);
    snprintf (p->broker_ep, sizeof p->broker_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p->collector_ep, sizeof p->collector_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p->log, sizeof p->log, "%s/%s.log", s_dir, tag);
    char minw[8];
    snprintf (minw, sizeof minw, "%d", n);
    char *bargv[] = {"resil-broker", "--db", tu_arg (ci), "--bind", p->broker_ep, "--lease", "20",
                     "--heartbeat", tu_heartbeat (), "--quiet", "--min-workers", minw, tu_arg (spec), NULL};
    p->broker = tu_spawn (bargv, p->log, NULL);
    char *cargv[] = {"resil-collector", "--broker", p->broker_ep, "--bind", p->collector_ep,
                     "--db", tu_arg (ci), "--heartbeat", tu_heartbeat (), NULL};
    p->collector = tu_spawn (cargv, p->log, NULL);
    for (int i = 0; i < n; i++) {
        char name[16];
        snprintf (name, sizeof name, "w%d", i);
        char *wargv[] = {"resil-worker", "--broker", p->broker_ep, "--name", name,
                         "--heartbeat", tu_heartbeat (), NULL};
        p->workers[i] = tu_spawn (wargv, p->log, NULL);
    }
    p->n_workers = n;
    int rc = tu_wait (p->broker, 600);
    int crc = tu_wait (p->collector, 60), wrc = 0;
    for (int i = 0; i < n; i++) {
        int r = tu_wait (p->workers[i], 60);
        if (r != 0)
            wrc = r;
    }
    if (rc || crc || wrc) {
        tu_dump_file (p->log);
        fprintf (stderr, "broker %d collector %d worker %d\n", rc, crc, wrc);
    }
    assert_int_equal (rc, 0);
    assert_int_equal (crc, 0);
    assert_int_equal (wrc, 0);
}

static void assert_same (const char *a_ci, const char *b_ci, const char *sql)
{
    char *a = tu_query_text (a_ci, sql), *b = tu_query_text (b_ci, sql);
    assert_non_null (a);
    assert_non_null (b);
    assert_true (strlen (a) > 0);
    assert_string_equal (a, b);
    free (a);
    free (b);
}

static void test_j1_study_two_workers_equal_one (void **state)
{
    char db2[64], db1[64], ci2[4096], ci1[4096], csv[4200], spec[4200];
    assert_int_equal (tu_db_create ("resil_e2e_imp2", db2, sizeof db2, ci2, sizeof ci2), 0);
    assert_int_equal (tu_db_create ("resil_e2e_imp1", db1, sizeof db1, ci1, sizeof ci1), 0);
    import_j1 (ci2, NULL);
    write_front (ci2, csv, sizeof csv);
    import_j1 (ci1, csv);
    char *a3[] = {"resil", "import", "weather", "--area", "j1", "--event", "front",
                  "--start", "2024-06-01T12Z", "--hours", "6", "--csv", csv, "--db", ci2, NULL};
    assert_int_equal (run_logged (a3, "import-weather-2"), 0);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.catalogue_events WHERE "
                                          "wind_typed"), 1);

    write_spec ("j1front", "j1", "front", spec, sizeof spec);
    pipeline_t p;
    pipeline_run (&p, ci2, spec, 2, "two");
    pipeline_run (&p, ci1, spec, 1, "one");

    long n_eps = tu_query_long (ci2, "SELECT count(*) FROM resil.episodes");
    assert_int_equal (n_eps, 2 * 40);
    assert_int_equal (tu_query_long (ci2, "SELECT count(DISTINCT worker) FROM resil.episodes"), 2);
    /* The study ran on the imported area and its imported event. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.studies s JOIN resil.areas "
                                          "a USING (area_id) WHERE a.name = 'j1'"), 1);
    assert_int_equal (tu_query_long (ci2, "SELECT n_patches FROM resil.events"),
                      tu_query_long (ci2, "SELECT n_patches FROM resil.areas WHERE name = 'j1'"));
    /* A 32 m/s front over overhead lines at F = 1.2 breaks something. */
    assert_true (tu_query_long (ci2, "SELECT sum(n_failed) FROM resil.episodes") > 0);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.summaries"), 2 * 3);

    const char *qs[] = {
        "SELECT event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory "
        "FROM resil.episodes ORDER BY 1, 2, 3",
        "SELECT event_idx, config_idx, metric, n, mean, sd, p05, p50, p95, observed, ratio "
        "FROM resil.summaries ORDER BY 1, 2, 3",
        "SELECT study_id FROM resil.studies"};
    for (int i = 0; i < 3; i++)
        assert_same (ci2, ci1, qs[i]);

    /* Refused before anything is written: an event without weather, an
     * area that is not stored. */
    assert_int_equal (tu_exec (ci1, "INSERT INTO resil.catalogue_events (area_id, name, "
                                    "start_time, n_hours, n_patches, observed, obs_start_time, "
                                    "observed_source) SELECT area_id, 'calm', now (), 2, 0, "
                                    "'{1,2}', now (), 'csv' FROM resil.areas"), 0);
    const char *bad[][3] = {{"noweather", "j1", "calm"}, {"noarea", "k9", "front"}};
    const char *needle[] = {"event calm on area j1 has no weather", "area \"k9\" is not stored"};
    for (int i = 0; i < 2; i++) {
        write_spec (bad[i][0], bad[i][1], bad[i][2], spec, sizeof spec);
        char log[4200];
        snprintf (log, sizeof log, "%s/%s.log", s_dir, bad[i][0]);
        char ep[64];
        snprintf (ep, sizeof ep, "tcp://127.0.0.1:%d", tu_free_port ());
        char *bargv[] = {"resil-broker", "--db", ci1, "--bind", ep, "--quiet", spec, NULL};
        pid_t b = tu_spawn (bargv, log, NULL);
        assert_int_equal (tu_wait (b, 60), 1);
        char *text = NULL;
        FILE *f = fopen (log, "r");
        assert_non_null (f);
        char line[4096];
        int found = 0;
        /* Log lines quote the reason with ' for " (broker.c unquote). */
        char want[128];
        snprintf (want, sizeof want, "%s", needle[i]);
        for (char *c = want; *c; c++)
            if (*c == '"')
                *c = '\'';
        while (fgets (line, sizeof line, f))
            found |= strstr (line, want) != NULL;
        fclose (f);
        free (text);
        if (!found)
            tu_dump_file (log);
        assert_true (found);
        assert_int_equal (tu_query_long (ci1, "SELECT count(*) FROM resil.studies"), 1);
    }
    tu_db_drop (db2);
    tu_db_drop (db1);
}

int main (void)
{
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-test-e2e-import-%d", (int) getpid ());
    mkdir (s_dir, 0755);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_j1_study_two_workers_equal_one),
    };
    int rc = cmocka_run_group_tests (tests, NULL, NULL);
    char cmd[4200];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    if (system (cmd) != 0)
        fprintf (stderr, "cannot remove %s\n", s_dir);
    return rc;
}
