/*
 * resil - the main job on one machine.
 *
 *   resil run [--db CONNINFO] [--workers N] [--data DIR] [--quiet] STUDY.json
 *   resil import opendss|swmm|weather|outages|survey ...   (cli/import.c)
 *   resil synth outages|survey ...                         (cli/synth_cmd.c)
 *   resil keygen ROLE NAME...                              (cli/keygen.c)
 *   resil migrate | resil roles ...                        (cli/dbadmin.c)
 *   resil submit | cancel | studies ...                    (cli/queue_cmd.c)
 *   resil status --broker EP                               (cli/status.c)
 *
 * Validates the study, makes sure a database is there (a project-owned local
 * PostgreSQL/PostGIS cluster when --db is not given), starts a broker and,
 * once it listens, N workers and a collector as in-process actors talking
 * over ipc:// sockets (the same code and protocol as the separate programs),
 * waits for the study to finish and prints only the summary table on stdout.
 * Progress and logs go to stderr.
 */
#include "broker.h"
#include "collector.h"
#include "conninfo.h"
#include "db.h"
#include "dbadmin.h"
#include "import.h"
#include "export.h"
#include "keygen.h"
#include "queue_cmd.h"
#include "log.h"
#include "report.h"
#include "findings.h"
#include "spec.h"
#include "status.h"
#include "synth_cmd.h"
#include "wire.h"
#include "worker.h"

#include <czmq.h>
#include <errno.h>
#include <stdbool.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { EXIT_OK = 0, EXIT_USAGE = 1, EXIT_DB = 2, EXIT_INTERNAL = 3, EXIT_INTERRUPTED = 4 };

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil run [options] STUDY.json\n"
             "       resil report [--db CONNINFO] [--data DIR] STUDY.json\n"
             "       resil findings [--db CONNINFO] [--data DIR] STUDY.json  (docs/findings.md)\n"
             "       resil import opendss|swmm|weather|outages|survey ... (resil import --help)\n"
             "       resil synth outages|survey --out DIR|FILE [--preset P] [--seed N] ... (--help)\n"
             "       resil export opendss --area NAME [--db CONNINFO] DIR  (an area as OpenDSS)\n"
             "       resil keygen [--dir DIR] broker|collector|worker|operator NAME... (--help)\n"
             "       resil migrate [--db CONNINFO]                  (resil migrate --help)\n"
             "       resil roles [--db CONNINFO] [--writer NAME]... [--analyst NAME]... (--help)\n"
             "       resil submit [--db CONNINFO] [--priority N] STUDY.json...  (queue a study)\n"
             "       resil cancel [--db CONNINFO] STUDY_ID...\n"
             "       resil studies [--db CONNINFO] [--all]        (the queue, with progress)\n"
             "       resil status --broker EP [--json]       (a running broker's state)\n"
             "       resil --help | --version\n"
             "\n"
             "Runs a study end to end on this machine: broker, N workers and a\n"
             "collector, results into PostgreSQL/PostGIS, summary table on stdout.\n"
             "\n"
             "options for run:\n"
             "  --db CONNINFO   libpq conninfo or URL (PG* variables honoured); without it\n"
             "                  a local cluster is started (or reused) under --data\n"
             "  --data DIR      folder of the local cluster (default: $RESIL_DATA, else\n"
             "                  ./var/pg)\n"
             "  --workers N     local workers (default: one per core)\n"
             "  --quiet         no progress lines on stderr\n"
             "\n"
             "report prints the summary table of a study already stored (for example one\n"
             "run by separate resil-broker / resil-worker / resil-collector programs).\n"
             "import puts real feeders, sewers, weather, outage snapshots and survey points\n"
             "into the database for studies on {\"generator\": \"database\"} (docs/import.md).\n"
             "synth outages writes the synthetic area's bundled events as hourly outage\n"
             "polygon snapshots, for import outages; synth survey its households' survey\n"
             "after those storms, for import survey (docs/synthetic.md).\n"
             "\n"
             "exit codes: 0 done, 1 bad input or usage, 2 database error,\n"
             "            3 internal error, 4 interrupted (what was stored stays stored)\n");
}

/* Waits for "DONE <code>" from an actor, or for "LISTENING" too when
 * listening is not NULL (the broker says it once its socket is bound).
 * Returns the code, -1 after LISTENING, or EXIT_INTERRUPTED / EXIT_INTERNAL
 * when the actor went away without saying either. */
static int s_wait_actor (zactor_t *actor, bool listening)
{
    while (true) {
        char *msg = zstr_recv (actor);
        if (!msg)
            return zsys_interrupted ? EXIT_INTERRUPTED : EXIT_INTERNAL;
        int code = -1;
        bool done = sscanf (msg, "DONE %d", &code) == 1;
        bool ready = listening && streq (msg, "LISTENING");
        zstr_free (&msg);
        if (done)
            return code;
        if (ready)
            return -1;
    }
}

/* Waits for the broker's "DONE <code>" and returns the code. The collector
 * may end first: with 0 when it left on the broker's Bye (the broker then
 * waits for it to hang up before it ends), and it is then destroyed here.
 * With any other code, unless interrupted, it failed (it leaves on its own
 * only on an error it cannot wait out, such as a failed migration), the
 * study cannot finish,
 * its code is returned at once (EXIT_INTERNAL when it gave none) and
 * *failed set; the caller then stops the broker. */
static int s_wait_study (zactor_t *broker, zactor_t **collector_p, bool *failed)
{
    zpoller_t *poller = zpoller_new (broker, *collector_p, NULL);
    if (!poller)
        return EXIT_INTERNAL;
    int rc = EXIT_INTERNAL;
    while (true) {
        void *which = zpoller_wait (poller, -1);
        if (!which || which == broker) {
            rc = s_wait_actor (broker, false);
            break;
        }
        int crc = s_wait_actor (*collector_p, false);
        zpoller_remove (poller, *collector_p);
        zactor_destroy (collector_p);
        /* Interrupted, every actor stops: the broker's code follows. */
        if (crc != EXIT_OK && !zsys_interrupted) {
            log_error ("the collector stopped before the study ended; stopping the study",
                       "code=%d", crc);
            rc = crc > EXIT_OK ? crc : EXIT_INTERNAL;
            *failed = true;
            break;
        }
    }
    zpoller_destroy (&poller);
    return rc;
}

/* Waits until deadline (zclock_mono ms) for "DONE <code>" from a peer the
 * broker has released, then destroys the actor. A peer still running at the
 * deadline missed the broker's Bye; destroying it sends $TERM, which stops
 * it at once. Returns the peer's code, or -1 when it had to be stopped. */
static int s_finish_peer (zactor_t **actor_p, int64_t deadline, const char *what)
{
    zactor_t *actor = *actor_p;
    zpoller_t *poller = zpoller_new (actor, NULL);
    int code = -1;
    while (poller) {
        int64_t left = deadline - zclock_mono ();
        if (!zpoller_wait (poller, left > 0 ? (int) left : 0))
            break;
        char *msg = zstr_recv (actor);
        if (!msg)
            break;
        bool done = sscanf (msg, "DONE %d", &code) == 1;
        zstr_free (&msg);
        if (done)
            break;
        code = -1;
    }
    zpoller_destroy (&poller);
    if (code < 0 && !zsys_interrupted)
        log_info ("still running after the broker finished; stopping it", "peer=%s", what);
    zactor_destroy (actor_p);
    return code;
}

/* Loads and checks the study spec and works out the database to use (a
 * local cluster under data when db is NULL). Returns EXIT_OK, or the exit
 * code with the reason printed and nothing left to free. */
static int s_load_study (const char *path, const char *db, const char *data, study_t *study,
                         char *conninfo, size_t conninfo_len)
{
    char err[1024];
    if (spec_load_file (path, study, err, sizeof err) != 0) {
        fprintf (stderr, "resil: %s\n", err);
        return EXIT_USAGE;
    }
    if (cli_conninfo (db, data, conninfo, conninfo_len) != 0) {
        study_clear (study);
        return EXIT_DB;
    }
    return EXIT_OK;
}

/* The options of resil run. */
typedef struct {
    const char *db, *data, *study_path;
    long workers;
    int quiet;
} run_opts_t;

/* resil run's defaults: the local cluster under $RESIL_DATA, one worker
 * per core. */
static void s_run_opts_defaults (run_opts_t *o)
{
    memset (o, 0, sizeof *o);
    o->data = getenv ("RESIL_DATA");
    o->workers = sysconf (_SC_NPROCESSORS_ONLN);
}

/* Parses resil run's options into o. Returns -1 when they are good, else
 * the exit code (EXIT_OK after --help). */
static int s_run_opts (int argc, char **argv, run_opts_t *o)
{
    static struct option opts[] = {
        {"db", required_argument, NULL, 'd'},      {"workers", required_argument, NULL, 'w'},
        {"data", required_argument, NULL, 'D'},    {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},          {NULL, 0, NULL, 0}};
    s_run_opts_defaults (o);
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': o->db = optarg; break;
        case 'D': o->data = optarg; break;
        case 'q': o->quiet = 1; break;
        case 'w': {
            char *end;
            o->workers = strtol (optarg, &end, 10);
            if (*end || o->workers < 1 || o->workers > 256) {
                fprintf (stderr, "resil: --workers: must be an integer in 1..256, got %s\n", optarg);
                return EXIT_USAGE;
            }
            break;
        }
        case 'h': s_usage (stdout); return EXIT_OK;
        default: s_usage (stderr); return EXIT_USAGE;
        }
    }
    if (optind != argc - 1) {
        s_usage (stderr);
        return EXIT_USAGE;
    }
    o->study_path = argv[optind];
    if (o->workers < 1)
        o->workers = 1;
    return -1;
}

/* Runs the broker, the collector and o->workers workers as actors on
 * ipc:// sockets in dir until the broker is done. Returns the exit code. */
static int s_run_actors (const run_opts_t *o, const char *conninfo, const char *dir)
{
    char broker_ep[256], collector_ep[256];
    snprintf (broker_ep, sizeof broker_ep, "ipc://%s/broker", dir);
    snprintf (collector_ep, sizeof collector_ep, "ipc://%s/collector", dir);
    broker_args_t bargs;
    broker_args_defaults (&bargs);
    bargs.study_path = o->study_path;
    bargs.db_conninfo = conninfo;
    bargs.bind = broker_ep;
    bargs.quiet = o->quiet;
    collector_args_t cargs;
    collector_args_defaults (&cargs);
    cargs.broker = broker_ep;
    cargs.bind = collector_ep;
    cargs.db_conninfo = conninfo;
    long workers = o->workers;
    worker_args_t *wargs = calloc ((size_t) workers, sizeof *wargs);
    zactor_t **wact = calloc ((size_t) workers, sizeof *wact);
    char (*names)[64] = calloc ((size_t) workers, sizeof *names);
    int rc = EXIT_INTERNAL;
    if (!wargs || !wact || !names)
        goto done;
    zactor_t *broker = zactor_new (broker_actor, &bargs);
    zactor_t *collector = NULL;
    bool collector_failed = false;
    /* The collector and the workers start once the broker listens: a study
     * the broker cannot prepare (bad event, database error) needs none, and
     * the exit code comes at once. */
    rc = broker ? s_wait_actor (broker, true) : EXIT_INTERNAL;
    if (rc < 0) {
        collector = zactor_new (collector_actor, &cargs);
        for (long i = 0; i < workers; i++) {
            snprintf (names[i], sizeof names[i], "local-%ld", i);
            worker_args_defaults (&wargs[i]);
            wargs[i].broker = broker_ep;
            wargs[i].name = names[i];
            /* A local worker whose broker is gone for good ends the run. */
            wargs[i].max_retries = 10;
            wact[i] = zactor_new (worker_actor, &wargs[i]);
        }
        rc = collector ? s_wait_study (broker, &collector, &collector_failed) : EXIT_INTERNAL;
    }
    /* The broker has said Bye to every peer and waited for them to hang up
     * (or was interrupted, which every actor sees): they end within
     * moments. One that has not ended a heartbeat later missed the Bye and
     * is stopped; the collector is never cut short while it stores what it
     * had pending at Bye, as it reads no command after Bye. When the
     * collector failed, the broker is stopped without a Bye (its peers
     * would wait for the next broker) and so are the workers, at once. */
    int64_t deadline = zclock_mono () + (collector_failed ? 0 : WIRE_HEARTBEAT_MS);
    zactor_destroy (&broker);
    if (collector) {
        int crc = s_finish_peer (&collector, deadline, "collector");
        if (rc == EXIT_OK && crc > EXIT_OK)
            rc = crc;
    }
    for (long i = 0; i < workers; i++)
        if (wact[i])
            s_finish_peer (&wact[i], deadline, names[i]);
done:
    free (names);
    free (wact);
    free (wargs);
    return rc;
}

/* Prints the summary table of the study with the given id (report.h, the
 * survey comparison included); a failure's reason goes to stderr after
 * what. */
static int s_print_summary (const char *conninfo, const char *study_id, const char *what)
{
    char err[1024];
    int rc = EXIT_OK;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn || report_summary (conn, study_id, stdout, err, sizeof err) != 0) {
        fprintf (stderr, "resil: %s%s\n", what, err);
        rc = EXIT_DB;
    }
    if (conn)
        PQfinish (conn);
    return rc;
}

static int s_cmd_run (int argc, char **argv)
{
    run_opts_t o;
    int rc = s_run_opts (argc, argv, &o);
    if (rc >= 0)
        return rc;
    /* Validate the spec before anything starts or is written. */
    study_t study = {0};
    char conninfo[4096], err[1024];
    if ((rc = s_load_study (o.study_path, o.db, o.data, &study, conninfo, sizeof conninfo)))
        return rc;
    /* Fail early, with the server's reason, when the database is not there. */
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn) {
        fprintf (stderr, "resil: %s\n", err);
        study_clear (&study);
        return EXIT_DB;
    }
    PQfinish (conn);
    char dir[] = "/tmp/resil-run-XXXXXX";
    if (!mkdtemp (dir)) {
        fprintf (stderr, "resil: cannot create a folder for sockets: %s\n", strerror (errno));
        study_clear (&study);
        return EXIT_INTERNAL;
    }
    rc = s_run_actors (&o, conninfo, dir);
    if (rc == EXIT_OK)
        rc = s_print_summary (conninfo, study.id, "cannot print the summary: ");
    study_clear (&study);
    char sock[300];
    snprintf (sock, sizeof sock, "%s/broker", dir);
    unlink (sock);
    snprintf (sock, sizeof sock, "%s/collector", dir);
    unlink (sock);
    rmdir (dir);
    return rc;
}

/* resil report: the summary table of a stored study, same bytes as run. */
static int s_cmd_report (int argc, char **argv)
{
    const char *db, *data;
    int opt = cli_db_options (argc, argv, 1, s_usage, &db, &data);
    if (opt >= 0)
        return opt;
    study_t study = {0};
    char conninfo[4096];
    int rc = s_load_study (argv[argc - 1], db, data, &study, conninfo, sizeof conninfo);
    if (rc != EXIT_OK)
        return rc;
    rc = s_print_summary (conninfo, study.id, "");
    study_clear (&study);
    return rc;
}

/* resil findings: the paper's findings of a finalized study, as Markdown. */
static int s_cmd_findings (int argc, char **argv)
{
    const char *db, *data;
    int opt = cli_db_options (argc, argv, 1, s_usage, &db, &data);
    if (opt >= 0)
        return opt;
    study_t study = {0};
    char conninfo[4096], err[1024];
    int rc = s_load_study (argv[argc - 1], db, data, &study, conninfo, sizeof conninfo);
    if (rc != EXIT_OK)
        return rc;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn || findings_markdown (conn, study.id, stdout, err, sizeof err) != 0) {
        fprintf (stderr, "resil findings: %s\n", err);
        rc = EXIT_DB;
    }
    if (conn)
        PQfinish (conn);
    study_clear (&study);
    return rc;
}

int main (int argc, char **argv)
{
    log_init ("resil", RLOG_INFO);
    if (argc < 2) {
        s_usage (stderr);
        return EXIT_USAGE;
    }
    if (!strcmp (argv[1], "--help") || !strcmp (argv[1], "-h")) {
        s_usage (stdout);
        return EXIT_OK;
    }
    if (!strcmp (argv[1], "--version")) {
        printf ("resil %s\n", RESIL_VERSION);
        return EXIT_OK;
    }
    if (!strcmp (argv[1], "run"))
        return s_cmd_run (argc - 1, argv + 1);
    if (!strcmp (argv[1], "report"))
        return s_cmd_report (argc - 1, argv + 1);
    if (!strcmp (argv[1], "findings"))
        return s_cmd_findings (argc - 1, argv + 1);
    if (!strcmp (argv[1], "import"))
        return cmd_import (argc - 1, argv + 1);
    if (!strcmp (argv[1], "synth"))
        return cmd_synth (argc - 1, argv + 1);
    if (!strcmp (argv[1], "export"))
        return cmd_export (argc - 1, argv + 1);
    if (!strcmp (argv[1], "keygen"))
        return cmd_keygen (argc - 1, argv + 1);
    if (!strcmp (argv[1], "migrate"))
        return cmd_migrate (argc - 1, argv + 1);
    if (!strcmp (argv[1], "roles"))
        return cmd_roles (argc - 1, argv + 1);
    if (!strcmp (argv[1], "submit"))
        return cmd_submit (argc - 1, argv + 1);
    if (!strcmp (argv[1], "cancel"))
        return cmd_cancel (argc - 1, argv + 1);
    if (!strcmp (argv[1], "studies"))
        return cmd_studies (argc - 1, argv + 1);
    if (!strcmp (argv[1], "status"))
        return cmd_status (argc - 1, argv + 1);
    fprintf (stderr, "resil: unknown command '%s' (try resil --help)\n", argv[1]);
    return EXIT_USAGE;
}
