/*
 * main.c - resil-collector: parses arguments into collector_args_t and runs
 * the collector's main loop (collector/collector.c).
 */
#include "collector.h"

#include "log.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil-collector --broker EP --bind EP [--advertise EP] [--db CONNINFO]\n"
             "                       [--heartbeat MS] [--window N] [--db-sessions N]\n"
             "                       [--cert FILE --allow DIR --broker-key FILE | --insecure]\n"
             "                       [--metrics ADDR]\n"
             "\n"
             "Receives episode results from resil workers, stores each episode exactly once in\n"
             "PostgreSQL/PostGIS (schema resil; migrations by its owner: resil migrate),\n"
             "acknowledges units to the "
             "broker after they are committed, and computes the study's summaries when the\n"
             "broker asks.\n"
             "\n"
             "  --broker EP       broker ROUTER endpoint, e.g. tcp://127.0.0.1:5555\n"
             "  --bind EP         where workers push results, e.g. tcp://*:5556\n"
             "  --advertise EP    endpoint workers are told to use (default: the bound one)\n"
             "  --db CONNINFO     libpq conninfo or URL (default: the PG* environment)\n"
             "  --heartbeat MS    heartbeat interval to the broker (default 1000)\n"
             "  --window N        units out at once with results for this collector; the\n"
             "                    broker sends no more its way until some are stored\n"
             "                    (default: the broker's, 512)\n"
             "  --db-sessions N   database sessions storing batches side by side, 1..16\n"
             "                    (default 2)\n"
             "  --cert FILE       the collector's certificate (resil keygen collector NAME):\n"
             "                    CURVE on both its sockets\n"
             "  --allow DIR       the public certificates of the workers let in\n"
             "  --broker-key FILE the broker's public certificate (with --cert)\n"
             "  --insecure        bind a non-loopback endpoint without keys\n"
             "  --metrics ADDR    serve Prometheus metrics at http://ADDR/metrics\n"
             "                    (HOST:PORT, or :PORT for every interface)\n"
             "  --verbose         debug logs\n"
             "  --help, --version\n"
             "\n"
             "Exit codes: 0 study finished (broker said bye), 1 usage error or bad endpoint,\n"
             "2 database error that waiting cannot fix (bad conninfo, failed migration),\n"
             "3 internal error (results socket could not be bound), 4 interrupted.\n"
             "Logs: one line per event on stderr. See docs/collector.md.\n");
}

int main (int argc, char **argv)
{
    collector_args_t args;
    collector_args_defaults (&args);
    int verbose = 0;
    static const struct option opts[] = {
        {"broker", required_argument, NULL, 'b'},   {"bind", required_argument, NULL, 'l'},
        {"advertise", required_argument, NULL, 'a'}, {"db", required_argument, NULL, 'd'},
        {"heartbeat", required_argument, NULL, 'H'}, {"verbose", no_argument, NULL, 'v'},
        {"window", required_argument, NULL, 'w'}, {"db-sessions", required_argument, NULL, 's'},
        {"help", no_argument, NULL, 'h'},           {"version", no_argument, NULL, 'V'},
        {"metrics", required_argument, NULL, 'M'},
        TRUST_LONG_OPTIONS,
        {NULL, 0, NULL, 0}};
    int c;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'b': args.broker = optarg; break;
        case 'l': args.bind = optarg; break;
        case 'a': args.advertise = optarg; break;
        case 'd': args.db_conninfo = optarg; break;
        case 'v': verbose = 1; break;
        case 'H': {
            char *end;
            long v = strtol (optarg, &end, 10);
            if (*end || v < 10 || v > 600000) {
                fprintf (stderr, "resil-collector: --heartbeat must be 10..600000 ms, got %s\n",
                         optarg);
                return 1;
            }
            args.heartbeat_ms = (uint32_t) v;
            break;
        }
        case 'w': {
            char *end;
            long v = strtol (optarg, &end, 10);
            if (*end || v < 1 || v > 1000000) {
                fprintf (stderr, "resil-collector: --window must be 1..1000000 units, got %s\n",
                         optarg);
                return 1;
            }
            args.window = (uint32_t) v;
            break;
        }
        case 's': {
            char *end;
            long v = strtol (optarg, &end, 10);
            if (*end || v < 1 || v > COLLECTOR_MAX_SESSIONS) {
                fprintf (stderr, "resil-collector: --db-sessions must be 1..%d, got %s\n",
                         COLLECTOR_MAX_SESSIONS, optarg);
                return 1;
            }
            args.sessions = (uint32_t) v;
            break;
        }
        case 'M': args.metrics = optarg; break;
        case 'h': s_usage (stdout); return 0;
        case 'V': printf ("resil-collector %s\n", RESIL_VERSION); return 0;
        default:
            if (trust_option (&args.trust, c, optarg))
                break;
            s_usage (stderr);
            return 1;
        }
    }
    if (optind < argc) {
        fprintf (stderr, "resil-collector: unexpected argument %s\n", argv[optind]);
        s_usage (stderr);
        return 1;
    }
    if (!args.broker || !args.bind) {
        fprintf (stderr, "resil-collector: --broker and --bind are required\n");
        s_usage (stderr);
        return 1;
    }
    log_init ("collector", verbose ? RLOG_DEBUG : RLOG_INFO);
    zsys_init ();
    return collector_run (&args);
}
