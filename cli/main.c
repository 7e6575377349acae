/*
 * resil - the main job on one machine.
 *
 *   resil run [--db CONNINFO] [--workers N] [--data DIR] [--quiet] STUDY.json
 *   resil import opendss|swmm|weather|outages|survey ...   (cli/import.c)
 *   resil synth outages ...                                (cli/synth_cmd.c)
 *
 * Validates the study, makes sure a database is there (a project-owned local
 * PostgreSQL/PostGIS cluster when --db is not given), starts a broker, N
 * workers and a collector as in-process actors talking over ipc:// sockets
 * (the same code and protocol as the separate programs), waits for the study
 * to finish and prints only the summary table on stdout. Progress and logs
 * go to stderr.
 */
#include "broker.h"
#include "collector.h"
#include "conninfo.h"
#include "db.h"
#include "import.h"
#include "log.h"
#include "report.h"
#include "spec.h"
#include "synth_cmd.h"
#include "worker.h"

#include <czmq.h>
#include <errno.h>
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
             "       resil import opendss|swmm|weather|outages|survey ... (resil import --help)\n"
             "       resil synth outages --out DIR [--preset P] [--seed N] ... (resil synth --help)\n"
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
             "polygon snapshots, for import outages (docs/synthetic.md).\n"
             "\n"
             "exit codes: 0 done, 1 bad input or usage, 2 database error,\n"
             "            3 internal error, 4 interrupted (what was stored stays stored)\n");
}

/* Waits for "DONE <code>" from an actor; returns the code, or -1 when the
 * actor went away without saying it. */
static int s_wait_done (zactor_t *actor)
{
    while (true) {
        char *msg = zstr_recv (actor);
        if (!msg)
            return zsys_interrupted ? EXIT_INTERRUPTED : -1;
        int code = -1;
        int matched = sscanf (msg, "DONE %d", &code) == 1;
        zstr_free (&msg);
        if (matched)
            return code;
    }
}

static int s_cmd_run (int argc, char **argv)
{
    static struct option opts[] = {
        {"db", required_argument, NULL, 'd'},      {"workers", required_argument, NULL, 'w'},
        {"data", required_argument, NULL, 'D'},    {"quiet", no_argument, NULL, 'q'},
        {"help", no_argument, NULL, 'h'},          {NULL, 0, NULL, 0}};
    const char *db = NULL, *data = getenv ("RESIL_DATA");
    long workers = sysconf (_SC_NPROCESSORS_ONLN);
    int quiet = 0, c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': db = optarg; break;
        case 'D': data = optarg; break;
        case 'q': quiet = 1; break;
        case 'w': {
            char *end;
            workers = strtol (optarg, &end, 10);
            if (*end || workers < 1 || workers > 256) {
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
    const char *study_path = argv[optind];
    if (workers < 1)
        workers = 1;

    /* Validate the spec before anything starts or is written. */
    char err[1024];
    study_t study = {0};
    if (spec_load_file (study_path, &study, err, sizeof err) != 0) {
        fprintf (stderr, "resil: %s\n", err);
        return EXIT_USAGE;
    }

    char conninfo[4096];
    if (cli_conninfo (db, data, conninfo, sizeof conninfo) != 0) {
        study_clear (&study);
        return EXIT_DB;
    }
    /* Fail early, with the server's reason, when the database is not there. */
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn) {
        fprintf (stderr, "resil: %s\n", err);
        study_clear (&study);
        return EXIT_DB;
    }
    PQfinish (conn);

    char dir_tmpl[] = "/tmp/resil-run-XXXXXX";
    if (!mkdtemp (dir_tmpl)) {
        fprintf (stderr, "resil: cannot create a folder for sockets: %s\n", strerror (errno));
        study_clear (&study);
        return EXIT_INTERNAL;
    }
    char broker_ep[256], collector_ep[256];
    snprintf (broker_ep, sizeof broker_ep, "ipc://%s/broker", dir_tmpl);
    snprintf (collector_ep, sizeof collector_ep, "ipc://%s/collector", dir_tmpl);

    broker_args_t bargs = {.study_path = study_path, .db_conninfo = conninfo,
                           .bind = broker_ep, .lease_s = 120, .heartbeat_ms = 1000,
                           .quiet = quiet};
    collector_args_t cargs = {.broker = broker_ep, .bind = collector_ep,
                              .db_conninfo = conninfo, .heartbeat_ms = 1000};
    worker_args_t *wargs = calloc ((size_t) workers, sizeof *wargs);
    zactor_t **wact = calloc ((size_t) workers, sizeof *wact);
    char (*names)[64] = calloc ((size_t) workers, sizeof *names);
    int rc = EXIT_INTERNAL;
    if (!wargs || !wact || !names)
        goto done;

    zactor_t *broker = zactor_new (broker_actor, &bargs);
    zactor_t *collector = zactor_new (collector_actor, &cargs);
    for (long i = 0; i < workers; i++) {
        snprintf (names[i], sizeof names[i], "local-%ld", i);
        wargs[i] = (worker_args_t){.broker = broker_ep, .name = names[i], .credit = 2,
                                   .heartbeat_ms = 1000, .max_retries = 10};
        wact[i] = zactor_new (worker_actor, &wargs[i]);
    }
    rc = s_wait_done (broker);
    if (rc < 0)
        rc = EXIT_INTERNAL;
    /* The broker said Bye to every peer; collect their exit codes. */
    int crc = s_wait_done (collector);
    if (rc == EXIT_OK && crc != EXIT_OK)
        rc = crc < 0 ? EXIT_INTERNAL : crc;
    for (long i = 0; i < workers; i++) {
        s_wait_done (wact[i]);
        zactor_destroy (&wact[i]);
    }
    zactor_destroy (&collector);
    zactor_destroy (&broker);

    if (rc == EXIT_OK) {
        conn = db_connect (conninfo, err, sizeof err);
        if (!conn || report_summary (conn, study.id, stdout, err, sizeof err) != 0) {
            fprintf (stderr, "resil: cannot print the summary: %s\n", err);
            rc = EXIT_DB;
        }
        if (conn)
            PQfinish (conn);
    }
done:
    free (names);
    free (wact);
    free (wargs);
    study_clear (&study);
    char sock[300];
    snprintf (sock, sizeof sock, "%s/broker", dir_tmpl);
    unlink (sock);
    snprintf (sock, sizeof sock, "%s/collector", dir_tmpl);
    unlink (sock);
    rmdir (dir_tmpl);
    return rc;
}

/* resil report: the summary table of a stored study, same bytes as run. */
static int s_cmd_report (int argc, char **argv)
{
    static struct option opts[] = {{"db", required_argument, NULL, 'd'},
                                   {"data", required_argument, NULL, 'D'},
                                   {"help", no_argument, NULL, 'h'},
                                   {NULL, 0, NULL, 0}};
    const char *db = NULL, *data = getenv ("RESIL_DATA");
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': db = optarg; break;
        case 'D': data = optarg; break;
        case 'h': s_usage (stdout); return EXIT_OK;
        default: s_usage (stderr); return EXIT_USAGE;
        }
    }
    if (optind != argc - 1) {
        s_usage (stderr);
        return EXIT_USAGE;
    }
    char err[1024];
    study_t study = {0};
    if (spec_load_file (argv[optind], &study, err, sizeof err) != 0) {
        fprintf (stderr, "resil: %s\n", err);
        return EXIT_USAGE;
    }
    char conninfo[4096];
    if (cli_conninfo (db, data, conninfo, sizeof conninfo) != 0) {
        study_clear (&study);
        return EXIT_DB;
    }
    int rc = EXIT_OK;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn || report_summary (conn, study.id, stdout, err, sizeof err) != 0) {
        fprintf (stderr, "resil: %s\n", err);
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
    if (!strcmp (argv[1], "import"))
        return cmd_import (argc - 1, argv + 1);
    if (!strcmp (argv[1], "synth"))
        return cmd_synth (argc - 1, argv + 1);
    fprintf (stderr, "resil: unknown command '%s' (try resil --help)\n", argv[1]);
    return EXIT_USAGE;
}
