/*
 * queue_cmd.c - resil submit, cancel and studies (see queue_cmd.h).
 */
#include "queue_cmd.h"

#include "ask.h"
#include "conninfo.h"
#include "db.h"
#include "queue.h"
#include "spec.h"

#include <getopt.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { EXIT_OK = 0, EXIT_USAGE = 1, EXIT_DB = 2 };

static void s_submit_usage (FILE *out)
{
    fprintf (out,
             "usage: resil submit [--db CONNINFO | --broker EP [--cert FILE --broker-key FILE]]\n"
             "                    [--data DIR] [--priority N] STUDY.json...\n"
             "\n"
             "Checks each study spec and queues it in the database for a broker serving the\n"
             "queue (resil-broker started without a study file), which runs the studies one\n"
             "after the other, higher priority first, then in submission order. A study is\n"
             "known by its id (the hash of its canonical spec): one already queued, running\n"
             "or done is left as it is; one that failed or was cancelled is queued again.\n"
             "Prints one line per study: its id and its state.\n"
             "\n"
             "  --db CONNINFO   libpq conninfo or URL (default: the local cluster)\n"
             "  --broker EP     send the studies to the broker serving the queue instead\n"
             "                  (no database login needed: the broker stores them; secured,\n"
             "                  with an operator certificate, --cert and --broker-key)\n"
             "  --data DIR      folder of the local cluster (default: $RESIL_DATA, else ./var/pg)\n"
             "  --priority N    integer, higher runs first (default 0)\n");
}

/* Sends one checked study to the broker (Submit) and prints its answer.
 * Returns the exit code. */
static int s_submit_to_broker (const char *broker, const trust_args_t *keys, const study_t *s,
                               const char *json, int priority)
{
    Resil__Submit sub = RESIL__SUBMIT__INIT;
    sub.spec = (char *) (uintptr_t) json;
    sub.priority = priority;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_SUBMIT;
    env.submit = &sub;
    Resil__Envelope *in = cli_ask_broker ("submit", broker, keys, &env,
                                          RESIL__ENVELOPE__BODY_SUBMIT_REPLY);
    if (!in)
        return EXIT_DB;
    const Resil__SubmitReply *r = in->submit_reply;
    int rc = EXIT_OK;
    if (r->error && *r->error) {
        fprintf (stderr, "resil submit: %s: the broker refused it: %s\n", s->name, r->error);
        rc = EXIT_USAGE;
    }
    else
        printf ("%s %s%s\n", r->study_id, r->state, r->added ? "" : " (already)");
    wire_free (in);
    return rc;
}

int cmd_submit (int argc, char **argv)
{
    static struct option opts[] = {{"db", required_argument, NULL, 'd'},
                                   {"data", required_argument, NULL, 'D'},
                                   {"priority", required_argument, NULL, 'p'},
                                   {"broker", required_argument, NULL, 'b'},
                                   {"help", no_argument, NULL, 'h'},
                                   TRUST_LONG_OPTIONS,
                                   {NULL, 0, NULL, 0}};
    const char *db = NULL, *data = getenv ("RESIL_DATA"), *broker = NULL;
    trust_args_t keys;
    memset (&keys, 0, sizeof keys);
    long priority = 0;
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        char *end = NULL;
        switch (c) {
        case 'd': db = optarg; break;
        case 'D': data = optarg; break;
        case 'p':
            priority = strtol (optarg, &end, 10);
            if (!end || *end || priority < -1000000 || priority > 1000000) {
                fprintf (stderr, "resil submit: --priority: an integer of -1000000..1000000, "
                                 "got '%s'\n", optarg);
                return EXIT_USAGE;
            }
            break;
        case 'b': broker = optarg; break;
        case 'h': s_submit_usage (stdout); return EXIT_OK;
        default:
            if (trust_option (&keys, c, optarg))
                break;
            s_submit_usage (stderr);
            return EXIT_USAGE;
        }
    }
    if (optind >= argc || (broker && db)) {
        s_submit_usage (stderr);
        return EXIT_USAGE;
    }
    /* Every spec is checked before any is queued. */
    int n = argc - optind;
    study_t *studies = calloc ((size_t) n, sizeof *studies);
    char **json = calloc ((size_t) n, sizeof *json);
    int rc = studies && json ? EXIT_OK : EXIT_USAGE;
    char err[1024];
    for (int i = 0; rc == EXIT_OK && i < n; i++) {
        if (spec_load_file (argv[optind + i], &studies[i], err, sizeof err) != 0
            || !(json[i] = spec_canonical_json (&studies[i], err, sizeof err))) {
            fprintf (stderr, "resil submit: %s\n", err);
            rc = EXIT_USAGE;
        }
    }
    for (int i = 0; broker && rc == EXIT_OK && i < n; i++)
        rc = s_submit_to_broker (broker, &keys, &studies[i], json[i], (int) priority);
    PGconn *conn = rc == EXIT_OK && !broker ? cli_db_connect ("submit", db, data, 1) : NULL;
    if (rc == EXIT_OK && !broker && !conn)
        rc = EXIT_DB;
    for (int i = 0; conn && rc == EXIT_OK && i < n; i++) {
        bool added = false;
        char state[QUEUE_STATE_LEN];
        if (db_queue_submit (conn, &studies[i], json[i], (int) priority, &added, state, err,
                             sizeof err) != 0) {
            fprintf (stderr, "resil submit: %s: %s\n", argv[optind + i], err);
            rc = EXIT_DB;
            break;
        }
        printf ("%s %s%s\n", studies[i].id, state, added ? "" : " (already)");
    }
    if (conn)
        PQfinish (conn);
    for (int i = 0; studies && json && i < n; i++) {
        free (json[i]);
        study_clear (&studies[i]);
    }
    free (json);
    free (studies);
    return rc;
}

static void s_cancel_usage (FILE *out)
{
    fprintf (out,
             "usage: resil cancel [--db CONNINFO] [--data DIR] STUDY_ID...\n"
             "\n"
             "Cancels queued or running studies (resil studies lists their ids). A running\n"
             "study stops within seconds, at its broker's next look; what it stored stays\n"
             "stored, and resil submit queues it again to go on from there.\n");
}

int cmd_cancel (int argc, char **argv)
{
    const char *db, *data;
    int opt = cli_db_options (argc, argv, -1, s_cancel_usage, &db, &data);
    if (opt >= 0)
        return opt;
    PGconn *conn = cli_db_connect ("cancel", db, data, 1);
    if (!conn)
        return EXIT_DB;
    int rc = EXIT_OK;
    for (int i = optind; i < argc; i++) {
        char was[QUEUE_STATE_LEN], err[1024];
        if (db_queue_cancel (conn, argv[i], was, err, sizeof err) != 0) {
            fprintf (stderr, "resil cancel: %s\n", err);
            rc = EXIT_DB;
            break;
        }
        if (!*was) {
            fprintf (stderr, "resil cancel: no study %s in the queue\n", argv[i]);
            rc = EXIT_USAGE;
        }
        else if (strcmp (was, "queued") == 0 || strcmp (was, "running") == 0)
            printf ("%s cancelled (was %s)\n", argv[i], was);
        else
            printf ("%s %s already, left as it is\n", argv[i], was);
    }
    PQfinish (conn);
    return rc;
}

static void s_studies_usage (FILE *out)
{
    fprintf (out,
             "usage: resil studies [--db CONNINFO] [--data DIR] [--all]\n"
             "\n"
             "Lists the queue of studies: those queued and running first (in the order a\n"
             "broker takes them), then the 20 that ended last (--all: every one), with\n"
             "state, priority, episodes stored of the study's total, and why a study\n"
             "failed or who cancelled it.\n");
}

int cmd_studies (int argc, char **argv)
{
    static struct option opts[] = {{"db", required_argument, NULL, 'd'},
                                   {"data", required_argument, NULL, 'D'},
                                   {"all", no_argument, NULL, 'a'},
                                   {"help", no_argument, NULL, 'h'},
                                   {NULL, 0, NULL, 0}};
    const char *db = NULL, *data = getenv ("RESIL_DATA");
    bool all = false;
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': db = optarg; break;
        case 'D': data = optarg; break;
        case 'a': all = true; break;
        case 'h': s_studies_usage (stdout); return EXIT_OK;
        default: s_studies_usage (stderr); return EXIT_USAGE;
        }
    }
    if (optind != argc) {
        s_studies_usage (stderr);
        return EXIT_USAGE;
    }
    PGconn *conn = cli_db_connect ("studies", db, data, 1);
    if (!conn)
        return EXIT_DB;
    queue_row_t *rows = NULL;
    size_t n = 0;
    char err[1024];
    int rc = db_queue_list (conn, all ? 0 : 20, &rows, &n, err, sizeof err);
    PQfinish (conn);
    if (rc != 0) {
        fprintf (stderr, "resil studies: %s\n", err);
        return EXIT_DB;
    }
    printf ("%-24s %-16s %-9s %8s %21s  %-19s %s\n", "STUDY", "NAME", "STATE", "PRIORITY",
            "EPISODES", "SUBMITTED", "NOTE");
    for (size_t i = 0; i < n; i++) {
        const queue_row_t *q = &rows[i];
        char eps[48] = "-";
        if (q->episodes_total >= 0)
            snprintf (eps, sizeof eps, "%lld/%lld", (long long) q->episodes_done,
                      (long long) q->episodes_total);
        printf ("%-24s %-16.16s %-9s %8d %21s  %-19.19s %s\n", q->study_id, q->name, q->state,
                q->priority, eps, q->submitted_at, q->reason);
    }
    free (rows);
    return EXIT_OK;
}
