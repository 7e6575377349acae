/*
 * test_e2e_params.c - parameter uncertainty end to end: resil-broker,
 * resil-collector and resil-worker as separate processes over tcp on
 * loopback into a real PostgreSQL, on a tiny-area study whose
 * configurations have distributions on damage, restoration and flood
 * fields.
 *
 * What must hold (issue 13, part 4):
 *   - two workers and one store the same bytes: every episode, every drawn
 *     value, every summary; and a third run with another unit size (so
 *     another study id) the same episodes and values;
 *   - every episode of an uncertain configuration has one value per
 *     distribution, and the values follow their distributions
 *     (Kolmogorov-Smirnov distance below the 0.1 % critical value);
 *   - the drawn fragility factor is the one the episode ran with: failures
 *     rise with it (rank correlation);
 *   - configurations with the same distribution draw the same values, and
 *     restoration-only differences keep identical failures (common random
 *     numbers under parameter uncertainty).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "testutil.h"

static char s_logdir[4096];

#define EPISODES 300
#define N_EVENTS 2
#define N_CONFIGS 4

/* ref: F lognormal; crit: the same F, criticality, speed uniform; coupled:
 * the same F, flood with a triangular delay; theta: a uniform primary
 * theta and a uniform k_v, F a plain number. */
static void write_spec (char *path, size_t len, const char *name, int unit_episodes)
{
    snprintf (path, len, "%s/e2e-params-%s.json", s_logdir, name);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fprintf (f,
             "{\"name\": \"params\", \"seed\": 4242, \"episodes\": %d, \"unit_episodes\": %d,\n"
             " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 3},\n"
             " \"events\": [\"2023-03-03-front\", \"2023-03-25-squall\"],\n"
             " \"defaults\": {\"fragility_factor\": {\"lognormal\": {\"median\": 0.8, "
             "\"sigma\": 0.15}}},\n"
             " \"configs\": [{\"name\": \"ref\"},\n"
             "   {\"name\": \"crit\", \"policy\": \"criticality\",\n"
             "    \"speed_kmh\": {\"uniform\": {\"min\": 20, \"max\": 60}}},\n"
             "   {\"name\": \"coupled\", \"flood\": {\"enabled\": true,\n"
             "    \"delay_h\": {\"triangular\": {\"min\": 0.5, \"mode\": 1, \"max\": 3}}}},\n"
             "   {\"name\": \"theta\", \"fragility_factor\": 0.8,\n"
             "    \"fragility\": {\"primary\": {\"theta\": {\"uniform\": {\"min\": 60, "
             "\"max\": 90}}}},\n"
             "    \"k_v\": {\"uniform\": {\"min\": 0, \"max\": 1}}}]}\n",
             EPISODES, unit_episodes);
    fclose (f);
}

typedef struct {
    pid_t broker, collector, workers[2];
    int n_workers;
    char broker_ep[64], collector_ep[64], log[4200];
} run_t;

/* Runs the study at spec on the database ci with n_workers workers and
 * waits for every program to finish; 0 when all exited 0. */
static int run_study (const char *ci, const char *spec, int n_workers, const char *tag)
{
    run_t r = {0};
    snprintf (r.broker_ep, sizeof r.broker_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (r.collector_ep, sizeof r.collector_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (r.log, sizeof r.log, "%s/e2e-params-%s.log", s_logdir, tag);
    unlink (r.log);
    char minw[16];
    snprintf (minw, sizeof minw, "%d", n_workers);
    char *bargv[] = {"resil-broker", "--db", tu_arg (ci), "--bind", r.broker_ep, "--lease", "20",
                     "--heartbeat", tu_heartbeat (), "--quiet", "--min-workers", minw,
                     tu_arg (spec), NULL};
    r.broker = tu_spawn (bargv, r.log, NULL);
    char *cargv[] = {"resil-collector", "--broker", r.broker_ep, "--bind", r.collector_ep,
                     "--db", tu_arg (ci), "--heartbeat", tu_heartbeat (), NULL};
    r.collector = tu_spawn (cargv, r.log, NULL);
    for (int i = 0; i < n_workers; i++) {
        char name[16];
        snprintf (name, sizeof name, "w%d", i);
        char *wargv[] = {"resil-worker", "--broker", r.broker_ep, "--name", name,
                         "--heartbeat", tu_heartbeat (), NULL};
        r.workers[i] = tu_spawn (wargv, r.log, NULL);
    }
    int rc = tu_wait (r.broker, 600);
    int crc = tu_wait (r.collector, 60), wrc = 0;
    for (int i = 0; i < n_workers; i++) {
        int w = tu_wait (r.workers[i], 60);
        wrc = w ? w : wrc;
    }
    if (rc || crc || wrc) {
        tu_dump_file (r.log);
        fprintf (stderr, "broker rc %d, collector rc %d, worker rc %d\n", rc, crc, wrc);
    }
    return rc || crc || wrc ? -1 : 0;
}

static const char *Q_EPISODES =
    "SELECT event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory "
    "FROM resil.episodes ORDER BY 1, 2, 3";
static const char *Q_PARAMS =
    "SELECT event_idx, config_idx, episode, field, value::text FROM resil.episode_params "
    "ORDER BY 1, 2, 3, 4";
static const char *Q_SUMMARIES =
    "SELECT event_idx, config_idx, metric, n, mean, sd, p05, p50, p95 FROM resil.summaries "
    "ORDER BY 1, 2, 3";
static const char *Q_FLOOD =
    "SELECT event_idx, config_idx, episode, cust_peak, persistence_h, cust_auc, area_peak_m2 "
    "FROM resil.flood_episodes ORDER BY 1, 2, 3";

static void assert_same (const char *a_ci, const char *b_ci, const char *sql)
{
    char *a = tu_query_text (a_ci, sql), *b = tu_query_text (b_ci, sql);
    assert_non_null (a);
    assert_non_null (b);
    assert_true (strlen (a) > 0);
    if (strcmp (a, b) != 0)
        fprintf (stderr, "differs: %s\n", sql);
    assert_string_equal (a, b);
    free (a);
    free (b);
}

/* The stored values of one (config, field) as doubles, sorted; *n set. */
static double *values_of (const char *ci, int config, const char *field, int *n)
{
    char sql[256];
    snprintf (sql, sizeof sql, "SELECT value::text FROM resil.episode_params WHERE config_idx = "
                               "%d AND field = '%s' ORDER BY value", config, field);
    char *t = tu_query_text (ci, sql);
    assert_non_null (t);
    int cap = 4096;
    double *v = malloc ((size_t) cap * sizeof *v);
    *n = 0;
    for (char *q = t; *q; q = strchr (q, '\n') + 1) {
        assert_true (*n < cap);
        v[(*n)++] = strtod (q, NULL);
    }
    free (t);
    return v;
}

static double phi (double z)
{
    return 0.5 * erfc (-z * M_SQRT1_2);
}

/* Kolmogorov-Smirnov distance of sorted x[0..n-1] from cdf. */
static double ks (const double *x, int n, double (*cdf) (double))
{
    double d = 0.0;
    for (int i = 0; i < n; i++) {
        double f = cdf (x[i]);
        d = fmax (d, fmax (f - (double) i / n, (double) (i + 1) / n - f));
    }
    return d;
}

static double cdf_f (double x) { return phi (log (x / 0.8) / 0.15); }
static double cdf_speed (double x) { return (x - 20.0) / 40.0; }
static double cdf_theta (double x) { return (x - 60.0) / 30.0; }
static double cdf_kv (double x) { return x; }
static double cdf_delay (double x)
{
    /* triangular (0.5, 1, 3) */
    return x <= 1.0 ? (x - 0.5) * (x - 0.5) / (2.5 * 0.5) : 1.0 - (3.0 - x) * (3.0 - x) / (2.5 * 2.0);
}

static void test_params_end_to_end (void **state)
{
    (void) state;
    char db2[64], db1[64], db3[64], ci2[4096], ci1[4096], ci3[4096];
    assert_int_equal (tu_db_create ("resil_e2e_params_two", db2, sizeof db2, ci2, sizeof ci2), 0);
    assert_int_equal (tu_db_create ("resil_e2e_params_one", db1, sizeof db1, ci1, sizeof ci1), 0);
    assert_int_equal (tu_db_create ("resil_e2e_params_unit", db3, sizeof db3, ci3, sizeof ci3), 0);
    char spec7[4200], spec60[4200];
    write_spec (spec7, sizeof spec7, "u7", 7);
    write_spec (spec60, sizeof spec60, "u60", 60);
    assert_int_equal (run_study (ci2, spec7, 2, "two"), 0);
    assert_int_equal (run_study (ci1, spec7, 1, "one"), 0);
    assert_int_equal (run_study (ci3, spec60, 1, "unit60"), 0);

    /* Every episode once, and one value per distribution of each. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes"),
                      N_EVENTS * N_CONFIGS * EPISODES);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episode_params"),
                      N_EVENTS * EPISODES * (1 + 2 + 2 + 2));
    char *t = tu_query_text (ci2, "SELECT config_idx, field, count(*) FROM resil.episode_params "
                                  "GROUP BY 1, 2 ORDER BY 1, 2");
    assert_string_equal (t, "0|fragility_factor|600\n"
                            "1|fragility_factor|600\n1|speed_kmh|600\n"
                            "2|flood.delay_h|600\n2|fragility_factor|600\n"
                            "3|fragility.primary.theta|600\n3|k_v|600\n");
    free (t);
    assert_int_equal (tu_query_long (ci2, "SELECT count(DISTINCT worker) FROM resil.episodes"), 2);

    /* Bit for bit whatever the workers; and whatever the unit size (the
     * third run is another study, its rows are compared without the id). */
    assert_same (ci2, ci1, "SELECT study_id FROM resil.studies");
    assert_same (ci2, ci1, Q_EPISODES);
    assert_same (ci2, ci1, Q_PARAMS);
    assert_same (ci2, ci1, Q_SUMMARIES);
    assert_same (ci2, ci1, Q_FLOOD);
    assert_same (ci2, ci3, Q_EPISODES);
    assert_same (ci2, ci3, Q_PARAMS);
    assert_same (ci2, ci3, Q_FLOOD);
    char *id2 = tu_query_text (ci2, "SELECT study_id FROM resil.studies");
    char *id3 = tu_query_text (ci3, "SELECT study_id FROM resil.studies");
    assert_string_not_equal (id2, id3);
    free (id2);
    free (id3);

    /* The values follow their distributions. */
    struct { int config; const char *field; double (*cdf) (double); } fit[] = {
        {0, "fragility_factor", cdf_f}, {1, "speed_kmh", cdf_speed},
        {2, "flood.delay_h", cdf_delay}, {3, "fragility.primary.theta", cdf_theta},
        {3, "k_v", cdf_kv},
    };
    for (size_t i = 0; i < sizeof fit / sizeof fit[0]; i++) {
        int n;
        double *v = values_of (ci2, fit[i].config, fit[i].field, &n);
        assert_int_equal (n, N_EVENTS * EPISODES);
        double d = ks (v, n, fit[i].cdf);
        if (d >= 1.95 / sqrt (n))
            fail_msg ("%s of config %d: KS distance %g over %d values", fit[i].field,
                      fit[i].config, d, n);
        free (v);
    }

    /* The same distribution, the same draws, in every configuration. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episode_params a JOIN "
                                          "resil.episode_params b USING (event_idx, episode, "
                                          "field) WHERE a.config_idx = 0 AND b.config_idx IN (1, "
                                          "2) AND a.field = 'fragility_factor' AND a.value = "
                                          "b.value"),
                      2 * N_EVENTS * EPISODES);
    /* Restoration and flood fields leave the failures alone. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes a JOIN "
                                          "resil.episodes b USING (event_idx, episode) WHERE "
                                          "a.config_idx = 0 AND b.config_idx IN (1, 2) AND "
                                          "a.n_failed = b.n_failed AND (b.config_idx = 1 OR "
                                          "a.auc = b.auc)"),
                      2 * N_EVENTS * EPISODES);
    /* The drawn F is the F the episode ran with: on the strong event the
     * failures rise with it (Spearman's rho; under independence its
     * standard error is 1 / sqrt(n - 1) = 0.058, so 0.3 is far out). */
    double rho = 0;
    t = tu_query_text (ci2, "SELECT corr (rp, rf) FROM (SELECT rank () OVER (ORDER BY e.n_failed)"
                            " AS rp, rank () OVER (ORDER BY p.value) AS rf FROM resil.episodes e"
                            " JOIN resil.episode_params p USING (study_id, event_idx, config_idx,"
                            " episode) WHERE e.config_idx = 0 AND e.event_idx = 0) r");
    assert_non_null (t);
    rho = strtod (t, NULL);
    free (t);
    if (!(rho > 0.3))
        fail_msg ("rank correlation of failures and F: %g", rho);
    fprintf (stderr, "rank correlation of failures and F on the strong event: %.3f\n", rho);
    /* The analysts' view joins it all. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.v_episode_params WHERE "
                                          "config = 'coupled' AND event = '2023-03-03-front'"),
                      2 * EPISODES);
    tu_db_drop (db2);
    tu_db_drop (db1);
    tu_db_drop (db3);
}

int main (void)
{
    if (!getenv ("RESIL_BIN_DIR")) {
        fprintf (stderr, "RESIL_BIN_DIR must be set (ctest sets it)\n");
        return 1;
    }
    tu_base_conninfo ();
    /* ctest runs the tests in build/tests: the programs' logs go beside them. */
    if (!getcwd (s_logdir, sizeof s_logdir)) {
        perror ("getcwd");
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_params_end_to_end),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
