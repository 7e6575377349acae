/*
 * test_e2e_pipeline.c - the real programs end to end: resil-broker,
 * resil-collector and resil-worker as separate processes over tcp on
 * loopback, into a real PostgreSQL/PostGIS (a fresh database per scenario).
 *
 * What must hold (issue 2): results identical bit for bit whatever the
 * number of workers; summaries equal an SQL recomputation from
 * resil.episodes; a broker killed mid-study (and a worker with it) resumes
 * from what the database holds and ends with the same episodes; a bad spec
 * or a database that is down fails clearly and writes nothing; resil run
 * prints the same bytes twice and warns about nothing, and exits at once
 * when its broker cannot prepare the study.
 *
 * With --collectors it runs only the several-collectors scenario (issue 8:
 * two collectors, and a collector killed and restarted, equal one). ctest
 * registers that as test_e2e_collectors, outside the sanitizer trees: it
 * runs the same programs as the rest, three times longer. With --trust the
 * attack scenario (test_e2e_trust), with --chaos the fault scenario
 * (test_e2e_chaos: kills and a PostgreSQL crash during one study).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "spec.h"
#include "testutil.h"

#include <jansson.h>
#include "trust.h"
#include "wire.h"

static char s_tiny[4096];
static char s_logdir[4096];

/* The columns that must agree between two runs of one study. */
static const char *Q_EPISODES =
    "SELECT event_idx, config_idx, episode, peak, duration, auc, n_failed, trajectory "
    "FROM resil.episodes ORDER BY 1, 2, 3";
static const char *Q_SUMMARIES =
    "SELECT event_idx, config_idx, metric, n, mean, sd, p05, p50, p95, observed, ratio, "
    "strict_hit, pragmatic_hit FROM resil.summaries ORDER BY 1, 2, 3";
static const char *Q_LADDERS =
    "SELECT event_idx, config_idx, n, metric, mean, sd, p05, p50, p95 "
    "FROM resil.ladders ORDER BY 1, 2, 3, 4";
static const char *Q_HITS =
    "SELECT config_idx, metric, n_events, strict_hits, pragmatic_hits "
    "FROM resil.hit_counts ORDER BY 1, 2";
static const char *Q_STABLE =
    "SELECT event_idx, config_idx, tolerance, stable_from_n FROM resil.stabilisation "
    "ORDER BY 1, 2";
static const char *Q_SENS =
    "SELECT family, fragility_factor, metric, mean_ratio, n_events "
    "FROM resil.sensitivity ORDER BY 1, 2, 3";

typedef struct {
    pid_t broker, collectors[2], workers[4];
    int n_workers, n_collectors;
    int min_workers; /* the broker issues nothing before this many joined */
    char broker_ep[64], collector_ep[2][64], log[4200];
    const char *conninfo;
    const char *window[2]; /* collectors' --window, NULL for the default */
    const char *sessions;  /* collectors' --db-sessions, NULL for the default */
    const char *keys;      /* certificates (s_keygen), NULL to run unsecured */
    int extra_workers;     /* workers beyond ours the broker waits for */
    int metrics_port;      /* > 0: the broker serves metrics on it, collector 0 on the next */
    int metrics_port2;     /* collector 0's metrics port (a free port of its own) */
    bool drain;            /* workers get --drain */
    char metrics_arg[2][32];
} pipeline_t;

/* A program's key arguments: --cert DIR/NAME.key_secret, and with it the
 * allow-list (servers) and the broker's key (clients). */
static int s_key_args (const pipeline_t *p, char **argv, int n, const char *name, bool server,
                       bool client)
{
    static char buf[8][4200];
    static int next;
    if (!p->keys)
        return n;
    char *cert = buf[next++ % 8], *allow = buf[next++ % 8], *broker = buf[next++ % 8];
    snprintf (cert, 4200, "%s/%s.key_secret", p->keys, name);
    snprintf (allow, 4200, "%s/allow", p->keys);
    snprintf (broker, 4200, "%s/broker.key", p->keys);
    argv[n++] = "--cert";
    argv[n++] = cert;
    if (server) {
        argv[n++] = "--allow";
        argv[n++] = allow;
    }
    if (client) {
        argv[n++] = "--broker-key";
        argv[n++] = broker;
    }
    return n;
}

static pid_t spawn_broker (pipeline_t *p, const char *conninfo, const char *spec)
{
    char minw[16];
    snprintf (minw, sizeof minw, "%d", p->min_workers + p->extra_workers);
    char *argv[24] = {"resil-broker", "--db", tu_arg (conninfo), "--bind", p->broker_ep,
                      "--lease", "20", "--heartbeat", tu_heartbeat (), "--quiet",
                      "--min-workers", minw};
    int n = s_key_args (p, argv, 12, "broker", true, false);
    if (p->metrics_port > 0) {
        snprintf (p->metrics_arg[0], sizeof p->metrics_arg[0], "127.0.0.1:%d", p->metrics_port);
        argv[n++] = "--metrics";
        argv[n++] = p->metrics_arg[0];
    }
    argv[n] = tu_arg (spec); /* NULL: the broker serves the queue */
    return tu_spawn (argv, p->log, NULL);
}

static pid_t spawn_worker (pipeline_t *p, int i)
{
    char name[32];
    snprintf (name, sizeof name, "w%d", i);
    char *argv[16] = {"resil-worker", "--broker", p->broker_ep, "--name", name,
                      "--heartbeat", tu_heartbeat ()};
    int n = s_key_args (p, argv, 7, name, false, true);
    if (p->drain)
        argv[n++] = "--drain";
    return tu_spawn (argv, p->log, NULL);
}

/* Collector i of the pipeline, on its own endpoint (the same one when it
 * is started again). */
static pid_t spawn_collector (pipeline_t *p, int i)
{
    char *argv[24] = {"resil-collector", "--broker", p->broker_ep, "--bind",
                      p->collector_ep[i], "--db", tu_arg (p->conninfo), "--heartbeat",
                      tu_heartbeat (), NULL};
    int n = 9;
    if (p->window[i]) {
        argv[n++] = "--window";
        argv[n++] = tu_arg (p->window[i]);
    }
    if (p->sessions) {
        argv[n++] = "--db-sessions";
        argv[n++] = tu_arg (p->sessions);
    }
    n = s_key_args (p, argv, n, "c0", true, true);
    if (p->metrics_port > 0 && i == 0) {
        snprintf (p->metrics_arg[1], sizeof p->metrics_arg[1], "127.0.0.1:%d",
                  p->metrics_port2);
        argv[n++] = "--metrics";
        argv[n++] = p->metrics_arg[1];
    }
    return tu_spawn (argv, p->log, NULL);
}

/* Starts broker, n_collectors collectors and n_workers workers on fresh
 * loopback ports; p's windows (set before the call) are kept. */
static void pipeline_start_n (pipeline_t *p, const char *conninfo, const char *spec,
                              int n_workers, int n_collectors, const char *tag)
{
    const char *window[2] = {p->window[0], p->window[1]};
    const char *sessions = p->sessions, *keys = p->keys;
    int extra = p->extra_workers, metrics_port = p->metrics_port, metrics_port2 = p->metrics_port2;
    bool drain = p->drain;
    memset (p, 0, sizeof *p);
    p->metrics_port = metrics_port;
    p->metrics_port2 = metrics_port2;
    p->drain = drain;
    memcpy (p->window, window, sizeof window);
    p->sessions = sessions;
    p->keys = keys;
    p->extra_workers = extra;
    p->conninfo = conninfo;
    snprintf (p->broker_ep, sizeof p->broker_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p->log, sizeof p->log, "%s/e2e-%s.log", s_logdir, tag);
    unlink (p->log);
    p->n_workers = n_workers;
    p->n_collectors = n_collectors;
    p->min_workers = n_workers;
    p->broker = spawn_broker (p, conninfo, spec);
    assert_true (p->broker > 0);
    for (int i = 0; i < n_collectors; i++) {
        snprintf (p->collector_ep[i], sizeof p->collector_ep[i], "tcp://127.0.0.1:%d",
                  tu_free_port ());
        p->collectors[i] = spawn_collector (p, i);
        assert_true (p->collectors[i] > 0);
    }
    for (int i = 0; i < n_workers; i++)
        p->workers[i] = spawn_worker (p, i);
}

static void pipeline_start (pipeline_t *p, const char *conninfo, const char *spec,
                            int n_workers, const char *tag)
{
    p->window[0] = p->window[1] = NULL;
    p->sessions = NULL;
    p->keys = NULL;
    p->extra_workers = 0;
    p->metrics_port = 0;
    p->drain = false;
    pipeline_start_n (p, conninfo, spec, n_workers, 1, tag);
}

/* Waits for the broker and then for every peer, which leave on its Bye. */
static int pipeline_wait (pipeline_t *p)
{
    int rc = tu_wait (p->broker, 600);
    int crc = 0;
    for (int i = 0; i < p->n_collectors; i++) {
        int r = tu_wait (p->collectors[i], 60);
        if (r != 0)
            crc = r;
    }
    int wrc = 0;
    for (int i = 0; i < p->n_workers; i++)
        if (p->workers[i] > 0) {
            int r = tu_wait (p->workers[i], 60);
            if (r != 0)
                wrc = r;
        }
    if (rc != 0 || crc != 0 || wrc != 0) {
        tu_dump_file (p->log);
        fprintf (stderr, "broker rc %d, collector rc %d, worker rc %d\n", rc, crc, wrc);
    }
    assert_int_equal (crc, 0);
    assert_int_equal (wrc, 0);
    return rc;
}

static void assert_same (const char *ci_a, const char *ci_b, const char *sql)
{
    char *a = tu_query_text (ci_a, sql), *b = tu_query_text (ci_b, sql);
    assert_non_null (a);
    assert_non_null (b);
    assert_true (strlen (a) > 0);
    if (strcmp (a, b) != 0)
        fprintf (stderr, "differs: %s\n", sql);
    assert_string_equal (a, b);
    free (a);
    free (b);
}

/* Two workers and one worker store the same episodes and summaries, and the
 * stored summaries equal a recomputation in SQL. */
static void test_two_workers_equal_one (void **state)
{
    char db2[64], db1[64], ci2[4096], ci1[4096];
    assert_int_equal (tu_db_create ("resil_e2e_two", db2, sizeof db2, ci2, sizeof ci2), 0);
    assert_int_equal (tu_db_create ("resil_e2e_one", db1, sizeof db1, ci1, sizeof ci1), 0);

    pipeline_t p = {0};
    pipeline_start (&p, ci2, s_tiny, 2, "two-workers");
    assert_int_equal (pipeline_wait (&p), 0);
    pipeline_start (&p, ci1, s_tiny, 1, "one-worker");
    assert_int_equal (pipeline_wait (&p), 0);

    /* Every (event, config, episode) once. */
    long expected = tu_query_long (
        ci2, "SELECT count(*) * (SELECT count(*) FROM resil.configs) * "
             "(SELECT max(episodes) FROM resil.studies) FROM resil.events");
    assert_true (expected > 0);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes"), expected);
    /* Both workers did some of the work (credit flow spreads units). */
    assert_true (tu_query_long (ci2, "SELECT count(DISTINCT worker) FROM resil.episodes") == 2);

    assert_same (ci2, ci1, Q_EPISODES);
    assert_same (ci2, ci1, Q_SUMMARIES);
    assert_same (ci2, ci1, Q_LADDERS);
    assert_same (ci2, ci1, Q_HITS);
    assert_same (ci2, ci1, Q_STABLE);
    assert_same (ci2, ci1, Q_SENS);

    /* The stored summaries against percentile_cont / avg / stddev_samp over
     * the stored episodes: the same rows, equal to rounding. */
    const char *recompute =
        "WITH v AS ("
        "  SELECT event_idx, config_idx, 'peak' AS metric, peak AS x FROM resil.episodes"
        "  UNION ALL SELECT event_idx, config_idx, 'duration', duration FROM resil.episodes"
        "  UNION ALL SELECT event_idx, config_idx, 'auc', auc FROM resil.episodes),"
        " r AS (SELECT event_idx, config_idx, metric, count(*) AS n, avg(x) AS mean,"
        "  stddev_samp(x) AS sd,"
        "  percentile_cont(0.05) WITHIN GROUP (ORDER BY x) AS p05,"
        "  percentile_cont(0.50) WITHIN GROUP (ORDER BY x) AS p50,"
        "  percentile_cont(0.95) WITHIN GROUP (ORDER BY x) AS p95"
        "  FROM v GROUP BY 1, 2, 3)"
        " SELECT count(*) FROM r FULL JOIN resil.summaries s USING (event_idx, config_idx, metric)"
        " WHERE s.n IS DISTINCT FROM r.n"
        "  OR abs(s.mean - r.mean) > 1e-9 * greatest(1, abs(r.mean))"
        "  OR abs(coalesce(s.sd, 0) - coalesce(r.sd, 0)) > 1e-9 * greatest(1, abs(r.sd))"
        "  OR abs(s.p05 - r.p05) > 1e-9 * greatest(1, abs(r.p05))"
        "  OR abs(s.p50 - r.p50) > 1e-9 * greatest(1, abs(r.p50))"
        "  OR abs(s.p95 - r.p95) > 1e-9 * greatest(1, abs(r.p95))"
        "  OR s.n IS NULL OR r.n IS NULL";
    assert_int_equal (tu_query_long (ci2, recompute), 0);
    assert_true (tu_query_long (ci2, "SELECT count(*) FROM resil.summaries") > 0);

    /* Hit counts agree with the per-event hits they count. */
    assert_int_equal (
        tu_query_long (ci2,
                       "SELECT count(*) FROM resil.hit_counts h JOIN ("
                       " SELECT config_idx, metric, count(*) FILTER (WHERE strict_hit) AS s,"
                       " count(*) FILTER (WHERE pragmatic_hit) AS p FROM resil.summaries"
                       " GROUP BY 1, 2) x USING (config_idx, metric)"
                       " WHERE h.strict_hits <> x.s OR h.pragmatic_hits <> x.p"),
        0);
    tu_db_drop (db2);
    tu_db_drop (db1);
}

/* A study on the tiny area, every bundled event, a reference and a
 * criticality configuration, written to s_logdir/e2e-NAME.json. */
static void write_spec (char *path, size_t len, const char *name, int seed, int episodes,
                        int unit_episodes)
{
    snprintf (path, len, "%s/e2e-%s.json", s_logdir, name);
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fprintf (f, "{\"name\": \"%s\", \"seed\": %d, \"episodes\": %d, \"unit_episodes\": %d,"
                " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 3},"
                " \"events\": [\"all\"], \"configs\": [{\"name\": \"reference\"},"
                " {\"name\": \"crit\", \"policy\": \"criticality\"}]}\n",
             name, seed, episodes, unit_episodes);
    fclose (f);
}

/* A bigger study, so that killing mid-way lands mid-way. */
static void write_resume_spec (char *path, size_t len)
{
    write_spec (path, len, "resume", 99, 400, 2);
}

/* The value of key=<number> on the last "study planned" line of the log,
 * or -1. */
static long planned_value (const char *log, const char *key)
{
    char *text = tu_read_file (log);
    long v = -1;
    const char *line = NULL;
    for (const char *q = text; q && (q = strstr (q, "study planned")) != NULL; q++)
        line = q;
    if (line) {
        char pat[64];
        snprintf (pat, sizeof pat, " %s=", key);
        const char *end = strchr (line, '\n');
        const char *k = strstr (line, pat);
        if (k && (!end || k < end))
            v = strtol (k + strlen (pat), NULL, 10);
    }
    free (text);
    return v;
}

/* Kill -9 the broker and one worker mid-study; a new broker resumes from the
 * database, planning exactly the units with an episode missing (its
 * "study planned" line against the stored episodes counted in SQL), the
 * surviving worker and the collector reconnect to it, and the stored
 * episodes equal those of an uninterrupted run. */
static void test_resume_after_kill (void **state)
{
    char spec[4200];
    write_resume_spec (spec, sizeof spec);
    char dbk[64], dbc[64], cik[4096], cic[4096];
    assert_int_equal (tu_db_create ("resil_e2e_kill", dbk, sizeof dbk, cik, sizeof cik), 0);
    assert_int_equal (tu_db_create ("resil_e2e_clean", dbc, sizeof dbc, cic, sizeof cic), 0);

    pipeline_t p = {0};
    pipeline_start (&p, cik, spec, 2, "kill");
    long total = 0, stored = 0;
    /* The broker creates the tables (migrations) and stores the study first. */
    for (int i = 0; i < 3000 && total <= 0; i++) {
        usleep (10000);
        if (tu_query_long (cik, "SELECT count(*) FROM pg_tables WHERE schemaname = 'resil'"
                                " AND tablename = 'events'") == 1)
            total = tu_query_long (cik, "SELECT count(*) * 2 * 400 FROM resil.events");
    }
    for (int i = 0; i < 3000 && total > 0; i++) {
        stored = tu_query_long (cik, "SELECT count(*) FROM resil.episodes");
        if (stored > total / 10)
            break;
        usleep (5000);
    }
    assert_true (stored > 0);
    tu_kill (p.broker);
    tu_kill (p.workers[1]);
    p.workers[1] = 0;
    long at_kill = tu_query_long (cik, "SELECT count(*) FROM resil.episodes");
    fprintf (stderr, "killed broker and a worker at %ld of %ld episodes\n", at_kill, total);
    /* The kill must land mid-study for the test to mean anything. */
    assert_true (at_kill < total);
    /* Results already on their way (the surviving worker's units) still
     * reach the database; once the count holds still for a second, it is
     * what the new broker will find. */
    long settled = -1;
    for (int i = 0, same = 0; i < 300 && same < 10; i++) {
        usleep (100000);
        long n = tu_query_long (cik, "SELECT count(*) FROM resil.episodes");
        same = n == settled ? same + 1 : 0;
        settled = n;
    }
    /* Units of 2 episodes: a unit is left out only when both are stored. */
    long complete = tu_query_long (cik, "SELECT count(*) FROM (SELECT 1 FROM resil.episodes "
                                        "GROUP BY event_idx, config_idx, episode / 2 "
                                        "HAVING count(*) = 2) u");
    /* Nothing stored is lost: the new broker starts from here. */
    p.min_workers = 1; /* one worker is left */
    p.broker = spawn_broker (&p, cik, spec);
    assert_int_equal (pipeline_wait (&p), 0);
    fprintf (stderr, "restart planned %ld units for %ld stored episodes\n",
             planned_value (p.log, "units"), settled);
    assert_int_equal (planned_value (p.log, "episodes_stored"), settled);
    assert_int_equal (planned_value (p.log, "units"), total / 2 - complete);
    assert_int_equal (planned_value (p.log, "episodes_to_run"), total - 2 * complete);
    assert_true (tu_query_long (cik, "SELECT count(*) FROM resil.episodes") == total);

    pipeline_start (&p, cic, spec, 2, "clean");
    assert_int_equal (pipeline_wait (&p), 0);
    assert_same (cik, cic, Q_EPISODES);
    assert_same (cik, cic, Q_SUMMARIES);
    tu_db_drop (dbk);
    tu_db_drop (dbc);
}

/* Waits until at least `fraction` of the study's episodes are stored. */
static long wait_stored (const char *ci, long total, double fraction)
{
    long stored = 0;
    for (int i = 0; i < 6000; i++) {
        stored = tu_query_long (ci, "SELECT count(*) FROM resil.episodes");
        if (stored >= (long) (fraction * (double) total))
            break;
        usleep (5000);
    }
    return stored;
}

/* Two collectors share a study: the broker spreads units over both (each
 * within its window, here 1 and 3 units), both store some, and episodes,
 * summaries, ladders, hits and per-feeder sums equal a one-collector run.
 * Then the collector of a one-collector run is killed -9 mid-study and
 * started again on its endpoint: the dead one's units go back on the
 * queue, results the workers pushed meanwhile reach the new process, and
 * the results are again the same. */
static void test_collectors_scale_and_restart (void **state)
{
    char spec[4200];
    write_resume_spec (spec, sizeof spec);
    char db1[64], db2[64], dbr[64], ci1[4096], ci2[4096], cir[4096];
    assert_int_equal (tu_db_create ("resil_e2e_c1", db1, sizeof db1, ci1, sizeof ci1), 0);
    assert_int_equal (tu_db_create ("resil_e2e_c2", db2, sizeof db2, ci2, sizeof ci2), 0);
    assert_int_equal (tu_db_create ("resil_e2e_cr", dbr, sizeof dbr, cir, sizeof cir), 0);
    const char *feeders = "SELECT event_idx, config_idx, feeder, trim_scale (sum (sum_cust_hours)),"
                          " trim_scale (sum (sum_sq_cust_hours)) FROM resil.feeder_hours"
                          " GROUP BY 1, 2, 3 ORDER BY 1, 2, 3";
    const char *vuln = "SELECT event_idx, config_idx, feeder, customers, n_episodes,"
                       " mean_cust_hours, sd_cust_hours, outage_hours_per_customer"
                       " FROM resil.feeder_vulnerability ORDER BY 1, 2, 3";

    pipeline_t p = {0};
    pipeline_start (&p, ci1, spec, 2, "one-collector");
    assert_int_equal (pipeline_wait (&p), 0);

    /* One database session each, so that two shards (sessions) are two
     * collectors. */
    p.window[0] = "1";
    p.window[1] = "3";
    p.sessions = "1";
    pipeline_start_n (&p, ci2, spec, 2, 2, "two-collectors");
    assert_int_equal (pipeline_wait (&p), 0);
    long total = tu_query_long (ci1, "SELECT count(*) FROM resil.episodes");
    assert_true (total > 0);
    assert_int_equal (tu_query_long (ci2, "SELECT count(*) FROM resil.episodes"), total);
    /* Each collector's database session adds into per-feeder rows of its
     * own: two shards mean both collectors stored episodes. */
    assert_int_equal (tu_query_long (ci2, "SELECT count(DISTINCT shard) FROM resil.feeder_hours"),
                      2);
    /* One collector finalised the study, once. */
    assert_int_equal (tu_count_in_file (p.log, "summaries stored"), 1);
    assert_same (ci1, ci2, Q_EPISODES);
    assert_same (ci1, ci2, Q_SUMMARIES);
    assert_same (ci1, ci2, Q_LADDERS);
    assert_same (ci1, ci2, Q_HITS);
    assert_same (ci1, ci2, Q_STABLE);
    assert_same (ci1, ci2, feeders);
    assert_same (ci1, ci2, vuln);

    /* The only collector is killed mid-study and started again at once on
     * its endpoint: nothing can be stored while it is away, so the study
     * finishes only through the restarted one. */
    p.window[0] = p.window[1] = NULL;
    p.sessions = "1";
    pipeline_start_n (&p, cir, spec, 2, 1, "collector-restart");
    long at_kill = wait_stored (cir, total, 0.3);
    tu_kill (p.collectors[0]);
    fprintf (stderr, "killed the collector at %ld of %ld episodes\n", at_kill, total);
    assert_true (at_kill > 0 && at_kill < total);
    p.collectors[0] = spawn_collector (&p, 0);
    assert_true (p.collectors[0] > 0);
    assert_int_equal (pipeline_wait (&p), 0);
    assert_int_equal (tu_query_long (cir, "SELECT count(*) FROM resil.episodes"), total);
    /* The killed session and the restarted one both stored episodes. */
    assert_int_equal (tu_query_long (cir, "SELECT count(DISTINCT shard) FROM resil.feeder_hours"),
                      2);
    assert_same (ci1, cir, Q_EPISODES);
    assert_same (ci1, cir, Q_SUMMARIES);
    assert_same (ci1, cir, Q_LADDERS);
    assert_same (ci1, cir, Q_HITS);
    assert_same (ci1, cir, feeders);
    assert_same (ci1, cir, vuln);
    tu_db_drop (db1);
    tu_db_drop (db2);
    tu_db_drop (dbr);
}

/* ---- Chaos (issue 10) ------------------------------------------------- */

/* Runs bash SCRIPT ARG... from the source tree and waits; its exit status. */
static int s_script (const char *script, const char *cmd, const char *arg)
{
    char path[4200];
    snprintf (path, sizeof path, "%s/scripts/%s", getenv ("RESIL_SOURCE_DIR"), script);
    char *argv[] = {"bash", path, tu_arg (cmd), tu_arg (arg), NULL};
    pid_t pid;
    if (posix_spawnp (&pid, "bash", NULL, NULL, argv, environ) != 0)
        return -1;
    int st;
    if (waitpid (pid, &st, 0) != pid)
        return -1;
    return WIFEXITED (st) ? WEXITSTATUS (st) : 128 + WTERMSIG (st);
}

/* The stored episode count, or -1 while the database cannot answer (it is
 * being restarted), without the complaint tu_query_long would print. */
static long s_stored_quiet (const char *ci)
{
    PGconn *c = PQconnectdb (ci);
    long n = -1;
    if (PQstatus (c) == CONNECTION_OK) {
        PGresult *r = PQexec (c, "SELECT count(*) FROM resil.episodes");
        if (PQresultStatus (r) == PGRES_TUPLES_OK)
            n = strtol (PQgetvalue (r, 0, 0), NULL, 10);
        PQclear (r);
    }
    PQfinish (c);
    return n;
}

/* One chaos run's state: the pipeline, the study's size and the seeded
 * stream that picks which worker dies when. */
typedef struct {
    pipeline_t p;
    const char *ci, *spec;
    long total, stored;
    unsigned seed;
    int worker_kills;
} chaos_t;

/* Polls for 50 ms: records the stored count and, one poll in six, kills a
 * random worker -9 and starts it again. */
static void s_chaos_tick (chaos_t *c)
{
    usleep (50000);
    long n = s_stored_quiet (c->ci);
    if (n >= 0)
        c->stored = n;
    if (rand_r (&c->seed) % 6 == 0) {
        int w = (int) (rand_r (&c->seed) % (unsigned) c->p.n_workers);
        tu_kill (c->p.workers[w]);
        c->p.workers[w] = spawn_worker (&c->p, w);
        c->worker_kills++;
    }
}

/* Ticks until fraction of the episodes are stored; fails when the study
 * ends first (the blow that follows must land mid-study) or stalls. */
static void s_chaos_until (chaos_t *c, double fraction, const char *next)
{
    for (int i = 0; i < 2400 && c->stored < (long) (fraction * (double) c->total); i++)
        s_chaos_tick (c);
    fprintf (stderr, "chaos: %s at %ld of %ld episodes\n", next, c->stored, c->total);
    if (c->stored >= c->total || c->stored < (long) (fraction * (double) c->total))
        tu_dump_file (c->p.log);
    assert_true (c->stored < c->total);
    assert_true (c->stored >= (long) (fraction * (double) c->total));
}

/* One small study under fire: workers killed -9 at random all along; the
 * collector killed -9 and started again; the broker killed -9 and started
 * again; PostgreSQL stopped as a crash would stop it (no shutdown
 * checkpoint) and started again; then the collector, the broker and a
 * worker at once. The stored episodes, summaries, ladders, hit counts,
 * stabilisation and per-feeder sums equal an undisturbed run
 * of the same study byte for byte, with every episode stored once. The
 * seed of the worker kills is printed (RESIL_CHAOS_SEED repeats a run). */
static void test_chaos (void **state)
{
    const char *dbdir = getenv ("RESIL_TEST_DB_DIR");
    if (!dbdir || !*dbdir)
        fail_msg ("RESIL_TEST_DB_DIR is not set: the chaos test restarts the suite's "
                  "PostgreSQL (scripts/localdb.sh) and must be run through scripts/test.sh");
    char spec[4200];
    /* Big enough to outlast the blows below. */
    write_spec (spec, sizeof spec, "chaos", 7, 4800, 2);
    char dbc[64], dbx[64], cic[4096], cix[4096];
    assert_int_equal (tu_db_create ("resil_e2e_calm", dbc, sizeof dbc, cic, sizeof cic), 0);
    assert_int_equal (tu_db_create ("resil_e2e_chaos", dbx, sizeof dbx, cix, sizeof cix), 0);

    chaos_t c = {.ci = cix, .spec = spec};
    pipeline_start (&c.p, cic, spec, 2, "calm");
    assert_int_equal (pipeline_wait (&c.p), 0);
    c.total = tu_query_long (cic, "SELECT count(*) FROM resil.episodes");
    assert_true (c.total > 0);

    const char *env_seed = getenv ("RESIL_CHAOS_SEED");
    c.seed = env_seed && *env_seed ? (unsigned) strtoul (env_seed, NULL, 10) : (unsigned) getpid ();
    fprintf (stderr, "chaos: seed %u (RESIL_CHAOS_SEED), %ld episodes\n", c.seed, c.total);
    pipeline_start (&c.p, cix, spec, 2, "chaos");

    s_chaos_until (&c, 0.10, "killing the collector");
    tu_kill (c.p.collectors[0]);
    c.p.collectors[0] = spawn_collector (&c.p, 0);

    s_chaos_until (&c, 0.25, "killing the broker");
    tu_kill (c.p.broker);
    c.p.broker = spawn_broker (&c.p, cix, spec);

    s_chaos_until (&c, 0.40, "crashing PostgreSQL");
    assert_int_equal (s_script ("localdb.sh", "crash", dbdir), 0);
    assert_int_equal (s_script ("localdb.sh", "start", dbdir), 0);

    s_chaos_until (&c, 0.60, "killing the collector, the broker and a worker at once");
    tu_kill (c.p.collectors[0]);
    tu_kill (c.p.broker);
    tu_kill (c.p.workers[0]);
    c.p.collectors[0] = spawn_collector (&c.p, 0);
    c.p.broker = spawn_broker (&c.p, cix, spec);
    c.p.workers[0] = spawn_worker (&c.p, 0);

    s_chaos_until (&c, 0.80, "letting the study finish");
    fprintf (stderr, "chaos: %d workers killed\n", c.worker_kills);
    assert_int_equal (pipeline_wait (&c.p), 0);

    /* 0 lost, 0 duplicated, the same bytes. */
    assert_int_equal (tu_query_long (cix, "SELECT count(*) FROM resil.episodes"), c.total);
    assert_int_equal (tu_query_long (cix, "SELECT count(*) FROM (SELECT DISTINCT event_idx,"
                                          " config_idx, episode FROM resil.episodes) d"),
                      c.total);
    const char *feeders = "SELECT event_idx, config_idx, feeder, trim_scale (sum (sum_cust_hours)),"
                          " trim_scale (sum (sum_sq_cust_hours)) FROM resil.feeder_hours"
                          " GROUP BY 1, 2, 3 ORDER BY 1, 2, 3";
    assert_same (cic, cix, Q_EPISODES);
    assert_same (cic, cix, Q_SUMMARIES);
    assert_same (cic, cix, Q_LADDERS);
    assert_same (cic, cix, Q_HITS);
    assert_same (cic, cix, Q_STABLE);
    assert_same (cic, cix, feeders);
    tu_db_drop (dbc);
    tu_db_drop (dbx);
}

/* ---- Many exits (issue 10, item 7) ------------------------------------ */

/* Twelve short studies, each with four workers that leave on the broker's
 * Bye: 48 worker exits (and 24 of broker and collector), every one 0. A
 * worker once aborted at exit with "double free or corruption" (1 exit in
 * 57, never reproduced since); in the AddressSanitizer tree this catches
 * any memory error on the way out (bench/worker_exits.sh runs more). */
static void test_worker_exits (void **state)
{
    char spec[4200];
    write_spec (spec, sizeof spec, "exits", 5, 8, 1);
    char db[64], ci[4096];
    assert_int_equal (tu_db_create ("resil_e2e_exits", db, sizeof db, ci, sizeof ci), 0);
    for (int round = 0; round < 12; round++) {
        pipeline_t p = {0};
        char tag[32];
        snprintf (tag, sizeof tag, "exits-%d", round);
        pipeline_start (&p, ci, spec, 4, tag);
        assert_int_equal (pipeline_wait (&p), 0);
        /* A fresh study each round, so every round runs and says Bye. */
        assert_int_equal (tu_exec (ci, "DELETE FROM resil.studies"), 0);
    }
    tu_db_drop (db);
}

/* ---- Graceful stop (issue 11) ------------------------------------------ */

/* SIGTERM on a worker started with --drain: it finishes the units it
 * holds, takes no more, says Bye and exits 0, and the broker requeues
 * nothing of it (no unit is run twice); SIGTERM on a worker without it
 * leaves at once and the broker gives its units to the others. The study
 * still ends with every episode, equal to an undisturbed run. */
static void test_drain (void **state)
{
    char spec[4200];
    write_spec (spec, sizeof spec, "drain", 21, 1600, 8);
    char dbd[64], dbc[64], cid[4096], cic[4096];
    assert_int_equal (tu_db_create ("resil_e2e_drain", dbd, sizeof dbd, cid, sizeof cid), 0);
    assert_int_equal (tu_db_create ("resil_e2e_dcalm", dbc, sizeof dbc, cic, sizeof cic), 0);
    pipeline_t p = {0};
    pipeline_start (&p, cic, spec, 2, "drain-calm");
    assert_int_equal (pipeline_wait (&p), 0);
    long total = tu_query_long (cic, "SELECT count(*) FROM resil.episodes");

    p.window[0] = p.window[1] = NULL;
    p.sessions = NULL;
    p.keys = NULL;
    p.extra_workers = 0;
    p.metrics_port = 0;
    p.drain = true;
    pipeline_start_n (&p, cid, spec, 3, 1, "drain");
    long at = wait_stored (cid, total, 0.2);
    assert_true (at < total);
    kill (p.workers[1], SIGTERM);
    assert_int_equal (tu_wait (p.workers[1], 60), 0);
    p.workers[1] = 0;
    assert_int_equal (tu_count_in_file (p.log, "worker draining"), 1);
    assert_int_equal (tu_count_in_file (p.log, "drained; leaving"), 1);
    long after = tu_query_long (cid, "SELECT count(*) FROM resil.episodes");
    fprintf (stderr, "drained a worker at %ld of %ld episodes (%ld when it left)\n", at, total,
             after);
    /* Two SIGTERMs: the first drains, the second leaves at once (exit 4). */
    kill (p.workers[2], SIGTERM);
    kill (p.workers[2], SIGTERM);
    int rc2 = tu_wait (p.workers[2], 60);
    assert_true (rc2 == 4 || rc2 == 0);
    p.workers[2] = 0;
    assert_int_equal (pipeline_wait (&p), 0);
    /* The drained worker's units were not run again. */
    char *log = tu_read_file (p.log);
    const char *w1 = strstr (log, "peer removed\" peer=w1 ");
    assert_non_null (w1);
    const char *eol = strchr (w1, '\n');
    const char *zero = strstr (w1, "units_requeued=0\n");
    assert_true (zero && eol && zero < eol);
    free (log);
    assert_same (cic, cid, Q_EPISODES);
    assert_same (cic, cid, Q_SUMMARIES);
    tu_db_drop (dbd);
    tu_db_drop (dbc);
}

/* ---- The queue of studies (issue 11) ---------------------------------- */

/* Runs resil with argv (after "resil") and returns its exit status; its
 * output is appended to the pipeline's log. */
static int s_resil (const pipeline_t *p, char **argv)
{
    char *full[16] = {"resil"};
    int n = 1;
    for (; argv[n - 1] && n < 15; n++)
        full[n] = argv[n - 1];
    full[n] = NULL;
    return tu_wait (tu_spawn (full, p->log, NULL), 120);
}

/* The queue state of a study ("" when absent). Caller frees. */
static char *s_queue_state (const char *ci, const char *study)
{
    char sql[256];
    snprintf (sql, sizeof sql,
              "SELECT coalesce ((SELECT state FROM resil.queue WHERE study_id = '%s'), '')",
              study);
    char *t = tu_query_text (ci, sql);
    if (t && *t)
        t[strlen (t) - 1] = '\0'; /* the row's newline */
    return t;
}

/* Waits up to timeout_s for study to reach state; fails otherwise. */
static void s_wait_state (const char *ci, const char *study, const char *want, double timeout_s)
{
    char *st = NULL;
    for (int i = 0; i < (int) (timeout_s * 20); i++) {
        free (st);
        st = s_queue_state (ci, study);
        if (st && strcmp (st, want) == 0)
            break;
        usleep (50000);
    }
    if (!st || strcmp (st, want) != 0)
        fail_msg ("study %s is '%s', not '%s'", study, st ? st : "?", want);
    free (st);
}

/* The study id a spec file resolves to. */
static void s_spec_id (const char *spec, char *id, size_t len)
{
    study_t s;
    char err[512];
    assert_int_equal (spec_load_file (spec, &s, err, sizeof err), 0);
    snprintf (id, len, "%s", s.id);
    study_clear (&s);
}

/* GET http://127.0.0.1:port/metrics: the body, or NULL. Caller frees. */
static char *s_http_metrics (int port)
{
    int fd = socket (AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons ((uint16_t) port)};
    a.sin_addr.s_addr = htonl (INADDR_LOOPBACK);
    if (fd < 0 || connect (fd, (struct sockaddr *) &a, sizeof a) != 0) {
        if (fd >= 0)
            close (fd);
        return NULL;
    }
    static const char req[] = "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n";
    if (write (fd, req, sizeof req - 1) != (ssize_t) (sizeof req - 1)) {
        close (fd);
        return NULL;
    }
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc (cap);
    ssize_t got;
    while (buf && len + 1 < cap && (got = read (fd, buf + len, cap - len - 1)) > 0)
        len += (size_t) got;
    close (fd);
    if (!buf)
        return NULL;
    buf[len] = '\0';
    char *body = strstr (buf, "\r\n\r\n");
    char *eol = strstr (buf, "\r\n");
    bool ok = body && eol && strncmp (buf, "HTTP/1.", 7) == 0 && strstr (buf, " 200 ")
              && strstr (buf, " 200 ") < eol;
    char *out = ok ? strdup (body + 4) : NULL;
    free (buf);
    return out;
}

/* The value of the unlabelled sample name in a metrics text; -1 if absent. */
static double s_metric (const char *text, const char *name)
{
    size_t n = strlen (name);
    for (const char *l = text; l && *l; l = strchr (l, '\n') ? strchr (l, '\n') + 1 : NULL)
        if (strncmp (l, name, n) == 0 && l[n] == ' ')
            return strtod (l + n + 1, NULL);
    return -1;
}

static bool s_alive (pid_t pid)
{
    return pid > 0 && waitpid (pid, NULL, WNOHANG) == 0;
}

/* A broker serving the queue (no study file) with one collector and two
 * workers: two studies submitted together run one after the other while
 * the workers and the collector stay up, each stored byte-identical to a
 * study-file run of the same spec; a third, bigger study is cancelled
 * mid-run (its stored episodes stay, the broker goes on to the next); the
 * broker is killed -9 mid-study and a new one resumes the study the queue
 * says was running, while a worker joins and another is killed; SIGTERM
 * stops the broker with exit 0 and the queue as it was. */
static void test_queue (void **state)
{
    char big[4200], a[4200], b[4200];
    write_spec (a, sizeof a, "queue-a", 11, 64, 4);
    write_spec (b, sizeof b, "queue-b", 12, 96, 8);
    const long big_episodes = 8000, big_total = big_episodes * 2 * 5; /* 2 configs, 5 events */
    write_spec (big, sizeof big, "queue-big", 13, (int) big_episodes, 4);
    char ida[128], idb[128], idbig[128];
    s_spec_id (a, ida, sizeof ida);
    s_spec_id (b, idb, sizeof idb);
    s_spec_id (big, idbig, sizeof idbig);
    char dbq[64], dbf[64], ciq[4096], cif[4096];
    assert_int_equal (tu_db_create ("resil_e2e_queue", dbq, sizeof dbq, ciq, sizeof ciq), 0);
    assert_int_equal (tu_db_create ("resil_e2e_qfile", dbf, sizeof dbf, cif, sizeof cif), 0);

    /* The reference: both studies from their files. */
    pipeline_t p = {0};
    pipeline_start (&p, cif, a, 2, "queue-file-a");
    assert_int_equal (pipeline_wait (&p), 0);
    pipeline_start (&p, cif, b, 2, "queue-file-b");
    assert_int_equal (pipeline_wait (&p), 0);

    p.window[0] = p.window[1] = NULL;
    p.sessions = NULL;
    p.keys = NULL;
    p.extra_workers = 0;
    /* Two ports each free when asked: port + 1 of a free one may be any
     * other process's ephemeral port (a libpq connection of another test). */
    p.metrics_port = tu_free_port ();
    p.metrics_port2 = tu_free_port ();
    pipeline_start_n (&p, ciq, NULL, 2, 1, "queue");
    pid_t collector = p.collectors[0], w0 = p.workers[0], w1 = p.workers[1];
    /* One study through the database, one through the broker itself. */
    char *sub[] = {"submit", "--db", ciq, a, NULL};
    assert_int_equal (s_resil (&p, sub), 0);
    char *sub_b[] = {"submit", "--broker", p.broker_ep, b, NULL};
    assert_int_equal (s_resil (&p, sub_b), 0);
    s_wait_state (ciq, ida, "done", 120);
    s_wait_state (ciq, idb, "done", 120);
    /* Nobody left or was restarted between the studies. */
    assert_true (s_alive (collector) && s_alive (w0) && s_alive (w1) && s_alive (p.broker));
    assert_int_equal (tu_count_in_file (p.log, "worker started"), 2);
    const char *q_eps = "SELECT study_id, event_idx, config_idx, episode, peak, duration, auc,"
                        " n_failed, trajectory FROM resil.episodes ORDER BY 1, 2, 3, 4";
    const char *q_sum = "SELECT study_id, event_idx, config_idx, metric, n, mean, sd, p05, p50,"
                        " p95, ratio, strict_hit, pragmatic_hit FROM resil.summaries"
                        " ORDER BY 1, 2, 3, 4";
    assert_same (cif, ciq, q_eps);
    assert_same (cif, ciq, q_sum);

    /* Cancelled mid-run: it stops and keeps what it stored. */
    char *sub_big[] = {"submit", "--db", ciq, big, NULL};
    assert_int_equal (s_resil (&p, sub_big), 0);
    s_wait_state (ciq, idbig, "running", 60);
    long mid = 0;
    for (int i = 0; i < 1200 && mid < 2000; i++) {
        usleep (50000);
        char sql[256];
        snprintf (sql, sizeof sql, "SELECT count(*) FROM resil.episodes WHERE study_id = '%s'",
                  idbig);
        mid = tu_query_long (ciq, sql);
    }
    /* Live numbers while it runs: resil status and both /metrics. */
    char status_out[4300];
    snprintf (status_out, sizeof status_out, "%s/e2e-queue-status.json", s_logdir);
    unlink (status_out);
    char *status[] = {"resil", "status", "--broker", p.broker_ep, "--json", NULL};
    assert_int_equal (tu_wait (tu_spawn (status, p.log, status_out), 30), 0);
    char *js = tu_read_file (status_out);
    assert_non_null (js);
    json_error_t jerr;
    json_t *root = json_loads (js, 0, &jerr);
    if (!root)
        fail_msg ("resil status --json printed '%s': %s", js, jerr.text);
    free (js);
    json_t *study = json_object_get (root, "study");
    assert_string_equal (json_string_value (json_object_get (study, "id")), idbig);
    assert_true (json_integer_value (json_object_get (study, "episodes_done")) > 0);
    assert_int_equal (json_integer_value (json_object_get (study, "episodes_total")), big_total);
    json_t *workers = json_object_get (root, "workers");
    assert_int_equal (json_array_size (workers), 2);
    size_t wi;
    json_t *wo;
    json_array_foreach (workers, wi, wo)
        assert_true (json_integer_value (json_object_get (wo, "episodes_done")) > 0);
    assert_int_equal (json_array_size (json_object_get (root, "collectors")), 1);
    json_decref (root);
    char *bm = s_http_metrics (p.metrics_port), *cm = s_http_metrics (p.metrics_port2);
    assert_non_null (bm);
    assert_non_null (cm);
    assert_true (s_metric (bm, "resil_broker_study_episodes_done") > 0);
    assert_true (s_metric (bm, "resil_broker_units_leased_total") > 0);
    assert_true (s_metric (bm, "resil_broker_workers") == 2);
    assert_true (s_metric (cm, "resil_collector_units_stored_total") > 0);
    assert_true (s_metric (cm, "resil_collector_database_up") == 1);
    free (bm);
    free (cm);

    char *cancel[] = {"cancel", "--db", ciq, idbig, NULL};
    assert_int_equal (s_resil (&p, cancel), 0);
    for (int i = 0; i < 200 && tu_count_in_file (p.log, "study cancelled; stopping it") == 0; i++)
        usleep (50000);
    assert_int_equal (tu_count_in_file (p.log, "study cancelled; stopping it"), 1);
    char *st = s_queue_state (ciq, idbig);
    assert_string_equal (st, "cancelled");
    free (st);
    char sql[256];
    snprintf (sql, sizeof sql, "SELECT count(*) FROM resil.episodes WHERE study_id = '%s'", idbig);
    long kept = tu_query_long (ciq, sql);
    assert_true (kept >= mid && kept < big_total);

    /* Queued again, it goes on from what is stored; the broker is killed
     * mid-way and a new one resumes it. */
    assert_int_equal (s_resil (&p, sub_big), 0);
    s_wait_state (ciq, idbig, "running", 60);
    for (int i = 0; i < 1200 && tu_query_long (ciq, sql) < kept + 2000; i++)
        usleep (50000);
    tu_kill (p.broker);
    st = s_queue_state (ciq, idbig);
    assert_string_equal (st, "running");
    free (st);
    p.broker = spawn_broker (&p, ciq, NULL);
    /* Workers join and leave while it runs: a third joins, the first is
     * killed -9. */
    long resumed = tu_query_long (ciq, sql);
    for (int i = 0; i < 1200 && tu_query_long (ciq, sql) < resumed + 1000; i++)
        usleep (50000);
    p.workers[2] = spawn_worker (&p, 2);
    p.n_workers = 3;
    tu_kill (p.workers[0]);
    p.workers[0] = 0;
    s_wait_state (ciq, idbig, "done", 300);
    assert_int_equal (tu_query_long (ciq, sql), big_total);
    assert_true (s_alive (collector) && s_alive (w1) && s_alive (p.workers[2]));
    assert_false (s_alive (w0));

    /* SIGTERM: the broker stops, exit 0; the queue stays as it was. */
    kill (p.broker, SIGTERM);
    assert_int_equal (tu_wait (p.broker, 30), 0);
    p.broker = 0;
    tu_kill (p.collectors[0]);
    tu_kill (p.workers[1]);
    tu_kill (p.workers[2]);
    assert_int_equal (tu_query_long (ciq, "SELECT count(*) FROM resil.queue WHERE state = 'done'"),
                      3);
    tu_db_drop (dbq);
    tu_db_drop (dbf);
}

/* ---- Trust (issue 10) ------------------------------------------------- */

/* Certificates in a fresh directory: the broker, collector c0, workers w0,
 * w1 and mallory (a keyed worker turned attacker), all in allow/. */
static void s_keygen (char dir[1024], size_t len)
{
    assert_true (snprintf (dir, len, "%s/e2e-keys-XXXXXX", s_logdir) < (int) len);
    assert_non_null (mkdtemp (dir));
    char allow[1100], err[256];
    snprintf (allow, sizeof allow, "%s/allow", dir);
    assert_int_equal (mkdir (allow, 0755), 0);
    struct { const char *name; trust_role_t role; } k[] = {
        {"broker", TRUST_ROLE_BROKER}, {"c0", TRUST_ROLE_COLLECTOR}, {"w0", TRUST_ROLE_WORKER},
        {"w1", TRUST_ROLE_WORKER},     {"mallory", TRUST_ROLE_WORKER}};
    for (size_t i = 0; i < sizeof k / sizeof k[0]; i++) {
        assert_int_equal (trust_keygen (dir, k[i].name, k[i].role, err, sizeof err), 0);
        if (k[i].role == TRUST_ROLE_BROKER)
            continue;
        char from[1200], to[1200];
        snprintf (from, sizeof from, "%s/%s.key", dir, k[i].name);
        snprintf (to, sizeof to, "%s/%s.key", allow, k[i].name);
        char *text = tu_read_file (from);
        assert_non_null (text);
        FILE *f = fopen (to, "w");
        assert_non_null (f);
        fputs (text, f);
        fclose (f);
        free (text);
    }
}

/* A peer of the test's own: a socket to ep, keyed with cert (NULL: none). */
static zsock_t *s_rogue (int type, const char *keys, const char *cert, const char *ep,
                         const char *server_key, trust_t **trust)
{
    char c[4200], b[4200], err[256];
    trust_args_t a = {0};
    if (cert) {
        snprintf (c, sizeof c, "%s/%s.key_secret", keys, cert);
        snprintf (b, sizeof b, "%s/broker.key", keys);
        a.cert = c;
        a.broker_key = b;
    }
    *trust = trust_new (&a, TRUST_ROLE_WORKER, err, sizeof err);
    assert_non_null (*trust);
    zsock_t *s = zsock_new (type);
    zsock_set_linger (s, 0);
    /* A socket whose handshake was refused has no pipe between reconnects:
     * a send then waits, so none may wait long. */
    zsock_set_sndtimeo (s, 500);
    assert_int_equal (trust_client (*trust, s, server_key, err, sizeof err), 0);
    assert_int_equal (zsock_connect (s, "%s", ep), 0);
    return s;
}

static void s_send (zsock_t *s, Resil__Envelope *env)
{
    assert_int_equal (wire_send (s, env), 0);
}

/* The next message on s of kind body (others skipped) within ms, or NULL;
 * heartbeats go out meanwhile so the broker keeps the peer. */
static Resil__Envelope *s_expect (zsock_t *s, Resil__Envelope__BodyCase body, int ms)
{
    int64_t end = zclock_mono () + ms;
    zpoller_t *p = zpoller_new (s, NULL);
    Resil__Envelope *got = NULL;
    while (!got && zclock_mono () < end) {
        if (zpoller_wait (p, 100) == s) {
            zframe_t *f = zframe_recv (s);
            char err[256];
            Resil__Envelope *env = f ? wire_unpack (f, err, sizeof err) : NULL;
            zframe_destroy (&f);
            if (env && env->body_case == body)
                got = env;
            else
                wire_free (env);
        }
        Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
        Resil__Envelope e = RESIL__ENVELOPE__INIT;
        e.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
        e.heartbeat = &hb;
        wire_send (s, &e);
    }
    zpoller_destroy (&p);
    return got;
}

static void s_hello (zsock_t *s, Resil__Role role, const char *endpoint)
{
    Resil__Hello h = RESIL__HELLO__INIT;
    h.role = role;
    h.name = "mallory";
    h.credit = 1;
    h.endpoint = wire_str (endpoint);
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HELLO;
    env.hello = &h;
    wire_send (s, &env); /* may time out on the socket without a key */
}

/* A UnitResult for unit `id` declaring episodes start..start+n-1 and
 * holding episodes from start + shift, each with peak 999999. */
static void s_push_forged (zsock_t *push, const Resil__WorkUnit *u, uint64_t id, uint32_t start,
                           uint32_t n, uint32_t shift, const uint8_t *token, size_t token_len)
{
    Resil__EpisodeResult eps[64], *ptrs[64];
    assert_true (n <= 64);
    for (uint32_t i = 0; i < n; i++) {
        resil__episode_result__init (&eps[i]);
        eps[i].episode = start + shift + i;
        eps[i].peak = 999999;
        ptrs[i] = &eps[i];
    }
    Resil__UnitResult r = RESIL__UNIT_RESULT__INIT;
    r.unit_id = id;
    r.study_id = u->study_id;
    r.event = u->event;
    r.config = u->config;
    r.n_episodes = n;
    r.episodes = ptrs;
    r.episode_start = start;
    r.episode_count = n;
    r.token.data = wire_bytes (token);
    r.token.len = token_len;
    r.worker = "mallory";
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_RESULT;
    env.result = &r;
    s_send (push, &env);
}

/* mallory, once the study runs: a collector Hello refused for its role; a
 * worker Hello welcomed; then, holding one real unit, acks for every unit,
 * errors for every unit it does not hold, and forged results pushed to the
 * collector (s_push_forged's calls); then Bye, which gives its unit back. */
static void s_mallory (const pipeline_t *p, long n_units)
{
    trust_t *t_none, *t_coll, *t_work, *t_push;
    /* No key: the handshake fails, nothing comes back. */
    zsock_t *none = s_rogue (ZMQ_DEALER, p->keys, NULL, p->broker_ep, NULL, &t_none);
    s_hello (none, RESIL__ROLE__ROLE_WORKER, NULL);
    Resil__Envelope *env = s_expect (none, RESIL__ENVELOPE__BODY_WELCOME, 1000);
    assert_null (env);

    zsock_t *coll = s_rogue (ZMQ_DEALER, p->keys, "mallory", p->broker_ep, NULL, &t_coll);
    s_hello (coll, RESIL__ROLE__ROLE_COLLECTOR, "tcp://127.0.0.1:9");
    env = s_expect (coll, RESIL__ENVELOPE__BODY_ERROR, 5000);
    assert_non_null (env);
    assert_int_equal (env->error->code, WIRE_ERR_DENIED);
    wire_free (env);

    zsock_t *work = s_rogue (ZMQ_DEALER, p->keys, "mallory", p->broker_ep, NULL, &t_work);
    s_hello (work, RESIL__ROLE__ROLE_WORKER, NULL);
    env = s_expect (work, RESIL__ENVELOPE__BODY_WELCOME, 5000);
    assert_non_null (env);
    wire_free (env);
    Resil__Envelope *unit = s_expect (work, RESIL__ENVELOPE__BODY_WORK, 30000);
    assert_non_null (unit);
    const Resil__WorkUnit *u = unit->work;
    for (long id = 1; id <= n_units; id++) {
        Resil__Ack a = RESIL__ACK__INIT;
        a.unit_id = (uint64_t) id;
        a.study_id = u->study_id;
        Resil__Envelope e = RESIL__ENVELOPE__INIT;
        e.body_case = RESIL__ENVELOPE__BODY_ACK;
        e.ack = &a;
        s_send (work, &e);
        if ((uint64_t) id == u->unit_id)
            continue;
        for (int k = 0; k < 3; k++) {
            Resil__Error er = RESIL__ERROR__INIT;
            er.code = WIRE_ERR_ENGINE;
            er.reason = "forged";
            er.unit_id = (uint64_t) id;
            e.body_case = RESIL__ENVELOPE__BODY_ERROR;
            e.error = &er;
            s_send (work, &e);
        }
    }
    zsock_t *push = s_rogue (ZMQ_PUSH, p->keys, "mallory", u->collector, u->collector_key,
                             &t_push);
    uint64_t other = u->unit_id == 1 ? 2 : u->unit_id - 1;
    static const uint8_t zero[32];
    /* Someone else's unit under this one's token; this one stretched; this
     * one's token over other episodes; no token; a unit never planned. */
    s_push_forged (push, u, other, u->episode_start, u->episode_count, 0, u->token.data,
                   u->token.len);
    s_push_forged (push, u, u->unit_id, u->episode_start, u->episode_count + 1, 0,
                   u->token.data, u->token.len);
    s_push_forged (push, u, u->unit_id, u->episode_start, u->episode_count, 1, u->token.data,
                   u->token.len);
    s_push_forged (push, u, u->unit_id, u->episode_start, u->episode_count, 0, zero,
                   sizeof zero);
    s_push_forged (push, u, 999999, 0, 1, 0, u->token.data, u->token.len);
    zclock_sleep (300); /* let the pushes go out before the socket closes */
    Resil__Bye bye = RESIL__BYE__INIT;
    bye.reason = "done forging";
    Resil__Envelope e = RESIL__ENVELOPE__INIT;
    e.body_case = RESIL__ENVELOPE__BODY_BYE;
    e.bye = &bye;
    s_send (work, &e);
    zclock_sleep (100);
    wire_free (unit);
    zsock_t *socks[] = {none, coll, work, push};
    for (size_t i = 0; i < 4; i++)
        zsock_destroy (&socks[i]);
    trust_destroy (&t_none);
    trust_destroy (&t_coll);
    trust_destroy (&t_work);
    trust_destroy (&t_push);
}

/* A study run with keys by real programs, with mallory attacking it, stores
 * exactly what an undisturbed unsecured run stores; an unsecured broker will
 * not bind every interface and touches no database when it refuses. */
static void test_trust (void **state)
{
    (void) state;
    char dbr[64], dbs[64], cir[4096], cis[4096];
    assert_int_equal (tu_db_create ("resil_e2e_tref", dbr, sizeof dbr, cir, sizeof cir), 0);
    assert_int_equal (tu_db_create ("resil_e2e_tsec", dbs, sizeof dbs, cis, sizeof cis), 0);
    pipeline_t p = {0};
    pipeline_start (&p, cir, s_tiny, 2, "trust-reference");
    assert_int_equal (pipeline_wait (&p), 0);
    long n_units = tu_query_long (cir, "SELECT count(*) FROM resil.episodes") / 16;
    assert_true (n_units > 0);

    char keys[1024];
    s_keygen (keys, sizeof keys);
    p.keys = keys;
    p.extra_workers = 1; /* mallory: the broker waits for her to begin */
    pipeline_start_n (&p, cis, s_tiny, 2, 1, "trust-secured");
    s_mallory (&p, n_units);
    assert_int_equal (pipeline_wait (&p), 0);
    assert_same (cir, cis, Q_EPISODES);
    assert_same (cir, cis, Q_SUMMARIES);
    assert_same (cir, cis, Q_LADDERS);
    assert_same (cir, cis, Q_HITS);
    assert_int_equal (tu_query_long (cis, "SELECT count(*) FROM resil.episodes WHERE peak = 999999"
                                          " OR worker = 'mallory'"), 0);
    /* Each forgery was refused and said so. */
    assert_true (tu_count_in_file (p.log, "hello as a collector from a worker certificate") >= 1);
    assert_true (tu_count_in_file (p.log, "an ack from a peer that is not a registered collector")
                 >= 1);
    assert_true (tu_count_in_file (p.log, "an error about a unit the peer does not hold") >= 1);
    assert_int_equal (tu_count_in_file (p.log, "result refused"), 5);
    assert_int_equal (tu_count_in_file (p.log, "its lease token does not match"), 4);
    assert_int_equal (tu_count_in_file (p.log, "its episodes are not the leased range"), 1);

    /* Unsecured, every interface: refused before the database is touched. */
    char bad[64], log[4200];
    snprintf (bad, sizeof bad, "tcp://0.0.0.0:%d", tu_free_port ());
    snprintf (log, sizeof log, "%s/e2e-trust-refused.log", s_logdir);
    unlink (log);
    char dbn[64], cin[4096];
    assert_int_equal (tu_db_create ("resil_e2e_tnone", dbn, sizeof dbn, cin, sizeof cin), 0);
    char *argv[] = {"resil-broker", "--db", cin, "--bind", bad, "--quiet", tu_arg (s_tiny), NULL};
    assert_int_equal (tu_wait (tu_spawn (argv, log, NULL), 60), 1);
    assert_int_equal (tu_count_in_file (log, "without keys"), 1);
    assert_int_equal (tu_query_long (cin, "SELECT count(*) FROM pg_namespace WHERE nspname = 'resil'"),
                      0);
    tu_db_drop (dbr);
    tu_db_drop (dbs);
    tu_db_drop (dbn);
}

static int file_contains (const char *path, const char *needle)
{
    FILE *f = fopen (path, "r");
    if (!f)
        return 0;
    char line[4096];
    int found = 0;
    while (!found && fgets (line, sizeof line, f))
        found = strstr (line, needle) != NULL;
    fclose (f);
    return found;
}

/* A malformed spec is refused with the field path, before anything is stored. */
static void test_bad_spec_writes_nothing (void **state)
{
    char db[64], ci[4096];
    assert_int_equal (tu_db_create ("resil_e2e_bad", db, sizeof db, ci, sizeof ci), 0);
    char spec[4200];
    snprintf (spec, sizeof spec, "%s/e2e-bad.json", s_logdir);
    FILE *f = fopen (spec, "w");
    fprintf (f, "{\"name\": \"bad\", \"seed\": 1, \"episodes\": 10,"
                " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 1},"
                " \"events\": [\"all\"], \"configs\": [{\"name\": \"a\"}, {\"name\": \"b\"},"
                " {\"name\": \"c\", \"crews\": -3}]}\n");
    fclose (f);
    pipeline_t p = {0};
    memset (&p, 0, sizeof p);
    snprintf (p.broker_ep, sizeof p.broker_ep, "tcp://127.0.0.1:%d", tu_free_port ());
    snprintf (p.log, sizeof p.log, "%s/e2e-bad.log", s_logdir);
    unlink (p.log);
    pid_t b = spawn_broker (&p, ci, spec);
    assert_int_equal (tu_wait (b, 60), 1);
    if (!file_contains (p.log, "configs[2].crews"))
        tu_dump_file (p.log);
    assert_true (file_contains (p.log, "configs[2].crews"));
    assert_int_equal (tu_query_long (ci, "SELECT count(*) FROM pg_tables WHERE schemaname = 'resil'"
                                         " AND tablename = 'studies'") == 0 ||
                          tu_query_long (ci, "SELECT count(*) FROM resil.studies") == 0,
                      1);

    /* A database that is down: exit 2 and a message naming the problem. */
    snprintf (p.log, sizeof p.log, "%s/e2e-dbdown.log", s_logdir);
    unlink (p.log);
    b = spawn_broker (&p, "host=/nonexistent-resil-socket-dir port=5999 dbname=x connect_timeout=2",
                      s_tiny);
    assert_int_equal (tu_wait (b, 60), 2);
    if (!file_contains (p.log, "nonexistent-resil-socket-dir"))
        tu_dump_file (p.log);
    assert_true (file_contains (p.log, "nonexistent-resil-socket-dir"));
    tu_db_drop (db);
}

/* resil run: in-process broker, workers and collector; the summary table on
 * stdout is the same bytes on a second run (which finds the study stored). */
static void test_resil_run_deterministic (void **state)
{
    char db[64], ci[4096];
    assert_int_equal (tu_db_create ("resil_e2e_run", db, sizeof db, ci, sizeof ci), 0);
    char out1[4200], out2[4200], log[4200];
    snprintf (out1, sizeof out1, "%s/e2e-run-1.out", s_logdir);
    snprintf (out2, sizeof out2, "%s/e2e-run-2.out", s_logdir);
    snprintf (log, sizeof log, "%s/e2e-run.log", s_logdir);
    unlink (out1);
    unlink (out2);
    unlink (log);
    char *argv[] = {"resil", "run", "--db", ci, "--workers", "2", s_tiny, NULL};
    assert_int_equal (tu_wait (tu_spawn (argv, log, out1), 600), 0);
    char *argv1[] = {"resil", "run", "--db", ci, "--workers", "1", "--quiet", s_tiny, NULL};
    assert_int_equal (tu_wait (tu_spawn (argv1, log, out2), 600), 0);
    char *a = tu_read_file (out1), *b = tu_read_file (out2);
    assert_non_null (a);
    assert_non_null (b);
    assert_true (strlen (a) > 100);
    /* Every bundled event appears in the table. */
    char *names = tu_query_text (ci, "SELECT name FROM resil.events ORDER BY event_idx");
    assert_non_null (names);
    for (char *line = strtok (names, "\n"); line; line = strtok (NULL, "\n"))
        assert_non_null (strstr (a, line));
    free (names);
    assert_string_equal (a, b);
    free (a);
    free (b);
    /* A clean run warns about nothing, on the way in or out (issue 8: no
     * "send failed" for a Bye to a peer that has already left). */
    if (file_contains (log, "level=warn") || file_contains (log, "level=error"))
        tu_dump_file (log);
    assert_false (file_contains (log, "level=warn"));
    assert_false (file_contains (log, "level=error"));
    tu_db_drop (db);
}

/* resil run on a study its broker cannot prepare (an area that is not
 * stored) exits 1 with the broker's reason, without waiting for its
 * in-process workers to give up on a broker that never listened. */
static void test_resil_run_prepare_fails (void **state)
{
    char db[64], ci[4096];
    assert_int_equal (tu_db_create ("resil_e2e_noarea", db, sizeof db, ci, sizeof ci), 0);
    char spec[4200], log[4200];
    snprintf (spec, sizeof spec, "%s/e2e-noarea.json", s_logdir);
    snprintf (log, sizeof log, "%s/e2e-noarea.log", s_logdir);
    unlink (log);
    FILE *f = fopen (spec, "w");
    assert_non_null (f);
    fprintf (f, "{\"name\": \"noarea\", \"seed\": 1, \"episodes\": 4,"
                " \"area\": {\"generator\": \"database\", \"name\": \"no_such_area\"},"
                " \"events\": [\"all\"], \"configs\": [{\"name\": \"reference\"}]}\n");
    fclose (f);
    char *argv[] = {"resil", "run", "--db", ci, "--workers", "2", spec, NULL};
    /* Before issue 8 this took the workers' 10 reconnects (minutes); the
     * bound only keeps a regression from hanging the suite. */
    int rc = tu_wait (tu_spawn (argv, log, NULL), 30);
    if (rc != 1 || !file_contains (log, "area.name"))
        tu_dump_file (log);
    assert_int_equal (rc, 1);
    assert_true (file_contains (log, "area.name"));
    /* No worker or collector was started for a study that never ran. */
    assert_false (file_contains (log, "worker started"));
    tu_db_drop (db);
}

int main (int argc, char **argv)
{
    const char *src = getenv ("RESIL_SOURCE_DIR");
    const char *bin = getenv ("RESIL_BIN_DIR");
    if (!src || !bin) {
        fprintf (stderr, "RESIL_SOURCE_DIR and RESIL_BIN_DIR must be set (ctest sets them)\n");
        return 1;
    }
    tu_base_conninfo ();
    snprintf (s_tiny, sizeof s_tiny, "%s/studies/tiny.json", src);
    /* ctest runs the tests in build/tests: the programs' logs go beside them. */
    if (!getcwd (s_logdir, sizeof s_logdir)) {
        perror ("getcwd");
        return 1;
    }
    if (argc == 2 && strcmp (argv[1], "--trust") == 0) {
        const struct CMUnitTest trust[] = {
            cmocka_unit_test (test_trust),
        };
        return cmocka_run_group_tests (trust, NULL, NULL);
    }
    if (argc == 2 && strcmp (argv[1], "--drain") == 0) {
        const struct CMUnitTest drain[] = {
            cmocka_unit_test (test_drain),
        };
        return cmocka_run_group_tests (drain, NULL, NULL);
    }
    if (argc == 2 && strcmp (argv[1], "--exits") == 0) {
        const struct CMUnitTest exits[] = {
            cmocka_unit_test (test_worker_exits),
        };
        return cmocka_run_group_tests (exits, NULL, NULL);
    }
    if (argc == 2 && strcmp (argv[1], "--queue") == 0) {
        const struct CMUnitTest queue[] = {
            cmocka_unit_test (test_queue),
        };
        return cmocka_run_group_tests (queue, NULL, NULL);
    }
    if (argc == 2 && strcmp (argv[1], "--chaos") == 0) {
        const struct CMUnitTest chaos[] = {
            cmocka_unit_test (test_chaos),
        };
        return cmocka_run_group_tests (chaos, NULL, NULL);
    }
    if (argc == 2 && strcmp (argv[1], "--collectors") == 0) {
        const struct CMUnitTest collectors[] = {
            cmocka_unit_test (test_collectors_scale_and_restart),
        };
        return cmocka_run_group_tests (collectors, NULL, NULL);
    }
    if (argc != 1) {
        fprintf (stderr, "usage: test_e2e_pipeline [--collectors | --trust | --chaos | --queue | "
                         "--exits | --drain]\n");
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_bad_spec_writes_nothing),
        cmocka_unit_test (test_two_workers_equal_one),
        cmocka_unit_test (test_resume_after_kill),
        cmocka_unit_test (test_resil_run_deterministic),
        cmocka_unit_test (test_resil_run_prepare_fails),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
