/*
 * test_e2e_flood.c - coupled power-flooding end to end: resil-broker,
 * resil-collector and two resil-worker processes over tcp on loopback run a
 * tiny study with a coupled configuration beside the reference, into a real
 * PostgreSQL/PostGIS; then the same study with one worker into another
 * fresh database.
 *
 * What must hold (issue 4): stored footprints are valid MultiPolygons in the
 * study area's SRID; some episodes flood; every coupled episode has its
 * flood row and only coupled ones do; the coupled configuration's power
 * results equal the reference's (the flood layer draws from its own
 * stream); every flood table equals the one-worker run's exactly.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "testutil.h"

#define EPISODES 64
#define N_EVENTS 2

static char s_spec[4200];
static char s_logdir[4096];

/* Every flood table with its natural key and every value column; fid is a
 * surrogate whose values depend on insertion order, so it is left out.
 * Geometries compare as their exact WKB. */
static const char *Q_FLOOD[] = {
    "SELECT event_idx, config_idx, episode, cust_peak, persistence_h, cust_auc, area_peak_m2, "
    "area_auc_m2h, peak_hour, flooded_customers FROM resil.flood_episodes ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, episode, peak_hour, area_m2, repaired, "
    "encode (ST_AsEWKB (geom), 'hex') FROM resil.flood_footprints ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, decile, n, power_auc_min, power_auc_max, p_any_cust, "
    "p_any_area, mean_cust_auc, mean_cust_peak FROM resil.flood_deciles ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, n, n_any_cust, share_any_cust, n_any_area, share_any_area, "
    "mean_cust_auc, pos_mean_cust_peak, pos_median_cust_peak, pos_p95_cust_peak "
    "FROM resil.flood_overall ORDER BY 1, 2",
    "SELECT event_idx, config_idx, cust_id, customers, n_flooded, n_episodes, share, "
    "encode (ST_AsEWKB (geom), 'hex') FROM resil.flood_frequency ORDER BY 1, 2, 3",
    "SELECT event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory "
    "FROM resil.episodes ORDER BY 1, 2, 3",
};

typedef struct {
    pid_t broker, collector, workers[2];
    int n_workers;
    char broker_ep[64], collector_ep[64], log[4200];
} pipeline_t;

static void pipeline_start (pipeline_t *p, const char *conninfo, int n_workers, const char *tag)
{
    memset (p, 0, sizeof *p);
    snprintf (p->broker_ep, sizeof p->broker_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p->collector_ep, sizeof p->collector_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p->log, sizeof p->log, "%s/e2e-flood-%s.log", s_logdir, tag);
    unlink (p->log);
    /* --min-workers: the broker holds units until every worker joined, so
     * the two workers really share the study. */
    char minw[16];
    snprintf (minw, sizeof minw, "%d", n_workers);
    char *bargv[] = {"resil-broker", "--db", tu_arg (conninfo), "--bind", p->broker_ep,
                     "--lease", "30", "--heartbeat", tu_heartbeat (), "--quiet",
                     "--min-workers", minw, s_spec, NULL};
    p->broker = tu_spawn (bargv, p->log, NULL);
    char *cargv[] = {"resil-collector", "--broker", p->broker_ep, "--bind", p->collector_ep,
                     "--db", tu_arg (conninfo), "--heartbeat", tu_heartbeat (), NULL};
    p->collector = tu_spawn (cargv, p->log, NULL);
    p->n_workers = n_workers;
    for (int i = 0; i < n_workers; i++) {
        char name[32];
        snprintf (name, sizeof name, "w%d", i);
        char *wargv[] = {"resil-worker", "--broker", p->broker_ep, "--name", name,
                         "--heartbeat", tu_heartbeat (), NULL};
        p->workers[i] = tu_spawn (wargv, p->log, NULL);
    }
    assert_true (p->broker > 0 && p->collector > 0);
}

/* Waits for the broker, then for the peers that leave on its Bye; every
 * exit code must be 0. */
static void pipeline_wait (pipeline_t *p)
{
    int rc = tu_wait (p->broker, 600);
    int crc = tu_wait (p->collector, 60);
    int wrc = 0;
    for (int i = 0; i < p->n_workers; i++) {
        int r = tu_wait (p->workers[i], 60);
        if (r != 0)
            wrc = r;
    }
    if (rc != 0 || crc != 0 || wrc != 0) {
        tu_dump_file (p->log);
        fprintf (stderr, "broker rc %d, collector rc %d, worker rc %d\n", rc, crc, wrc);
    }
    assert_int_equal (rc, 0);
    assert_int_equal (crc, 0);
    assert_int_equal (wrc, 0);
}

static void write_spec (void)
{
    snprintf (s_spec, sizeof s_spec, "%s/e2e-flood.json", s_logdir);
    FILE *f = fopen (s_spec, "w");
    assert_non_null (f);
    /* The two strongest bundled events; the reference and its coupled twin. */
    fprintf (f, "{\"name\": \"flood-e2e\", \"seed\": 4242, \"episodes\": %d,"
                " \"unit_episodes\": 8,"
                " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 7},"
                " \"events\": [\"2023-08-24-derecho\", \"2023-03-03-front\"],"
                " \"configs\": [{\"name\": \"reference\"},"
                " {\"name\": \"coupled\", \"flood\": {\"enabled\": true}}]}\n",
             EPISODES);
    fclose (f);
}

static void assert_same (const char *ci_a, const char *ci_b, const char *sql)
{
    char *a = tu_query_text (ci_a, sql), *b = tu_query_text (ci_b, sql);
    assert_non_null (a);
    assert_non_null (b);
    if (strcmp (a, b) != 0)
        fprintf (stderr, "differs between the two-worker and one-worker runs: %s\n", sql);
    assert_string_equal (a, b);
    free (a);
    free (b);
}

static void test_coupled_two_workers_equal_one (void **state)
{
    (void) state;
    write_spec ();
    char db2[64], db1[64], ci2[4096], ci1[4096];
    assert_int_equal (tu_db_create ("resil_e2e_flood_two", db2, sizeof db2, ci2, sizeof ci2), 0);
    assert_int_equal (tu_db_create ("resil_e2e_flood_one", db1, sizeof db1, ci1, sizeof ci1), 0);
    pipeline_t p;
    pipeline_start (&p, ci2, 2, "two-workers");
    pipeline_wait (&p);
    pipeline_start (&p, ci1, 1, "one-worker");
    pipeline_wait (&p);

    /* Every episode stored; flood rows for exactly the coupled ones. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes"),
                      2 * N_EVENTS * EPISODES);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_episodes f "
                                          "JOIN resil.configs c USING (study_id, config_idx) "
                                          "WHERE c.name = 'coupled'"),
                      N_EVENTS * EPISODES);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_episodes f "
                                          "JOIN resil.configs c USING (study_id, config_idx) "
                                          "WHERE c.name <> 'coupled'"),
                      0);
    assert_true (tu_query_long (ci2, "SELECT count(DISTINCT worker) FROM resil.episodes") == 2);

    /* Some episodes flood, and each of those has one valid footprint in the
     * area's SRID. */
    long n_pos = tu_query_long (ci2, "SELECT count(*) FROM resil.flood_episodes "
                                     "WHERE area_peak_m2 > 0");
    fprintf (stderr, "flood-positive episodes: %ld of %d\n", n_pos, N_EVENTS * EPISODES);
    assert_true (n_pos > 0);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_footprints"), n_pos);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_footprints p "
                                          "JOIN resil.studies s USING (study_id) "
                                          "JOIN resil.areas a USING (area_id) "
                                          "WHERE NOT ST_IsValid (p.geom) "
                                          "OR ST_SRID (p.geom) <> a.srid "
                                          "OR GeometryType (p.geom) <> 'MULTIPOLYGON' "
                                          "OR ST_IsEmpty (p.geom)"),
                      0);
    /* The worker's flooded area is the stored polygon's (same GEOS area to
     * rounding) unless it had to be repaired. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_footprints p "
                                          "JOIN resil.flood_episodes f USING (study_id, "
                                          "event_idx, config_idx, episode) WHERE NOT p.repaired "
                                          "AND abs (p.area_m2 - f.area_peak_m2) > "
                                          "1e-6 * f.area_peak_m2"),
                      0);
    /* The frequency layer has every (group, customer) flooded at least once. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_frequency"),
                      tu_query_long (ci2, "SELECT count(DISTINCT (event_idx, config_idx, u)) "
                                          "FROM resil.flood_episodes, "
                                          "unnest (flooded_customers) AS u"));
    /* Ten deciles per coupled group (ntile: 64 = 4 x 7 + 6 x 6), covering
     * every episode once. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.flood_deciles"),
                      10 * N_EVENTS);
    assert_int_equal (tu_query_long (ci2, "SELECT sum(n) FROM resil.flood_deciles"),
                      N_EVENTS * EPISODES);

    /* Common random numbers: the coupled configuration's power episodes
     * are the reference's, bit for bit. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes r "
                                          "JOIN resil.episodes c USING (study_id, event_idx, "
                                          "episode) WHERE r.config_idx = 0 AND c.config_idx = 1 "
                                          "AND (r.peak, r.duration, r.auc, r.n_failed, "
                                          "r.trajectory) IS DISTINCT FROM (c.peak, c.duration, "
                                          "c.auc, c.n_failed, c.trajectory)"),
                      0);

    /* Identical flood results whatever the number of workers. */
    for (size_t i = 0; i < sizeof Q_FLOOD / sizeof Q_FLOOD[0]; i++)
        assert_same (ci2, ci1, Q_FLOOD[i]);
    tu_db_drop (db2);
    tu_db_drop (db1);
}

int main (void)
{
    const char *src = getenv ("RESIL_SOURCE_DIR");
    const char *bin = getenv ("RESIL_BIN_DIR");
    if (!src || !bin) {
        fprintf (stderr, "RESIL_SOURCE_DIR and RESIL_BIN_DIR must be set (ctest sets them)\n");
        return 1;
    }
    tu_base_conninfo ();
    /* ctest runs the tests in build/tests: the programs' logs go beside them. */
    if (!getcwd (s_logdir, sizeof s_logdir)) {
        perror ("getcwd");
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_coupled_two_workers_equal_one),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
