/*
 * resil-broker - plans a study and leases its episode units to workers.
 * Argument parsing only; the program is broker_run (broker.c).
 */
#include "broker.h"
#include "log.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil-broker [--db CONNINFO] [--bind EP] [--lease SEC] [--heartbeat MS]\n"
             "                    [--quiet] [--cert FILE --allow DIR | --insecure] [--metrics ADDR]\n"
             "                    [STUDY.json]\n"
             "\n"
             "Plans a study into episode work units (skipping episodes the database\n"
             "already holds), serves the study blob and leases the units to resil-worker\n"
             "processes; resil-collector stores the results. With STUDY.json it runs that\n"
             "study and exits; without, it serves the database's queue of studies (resil\n"
             "submit) one after the other until stopped (SIGTERM/SIGINT, exit 0), while\n"
             "workers and collectors stay connected between studies.\n"
             "\n"
             "  --db CONNINFO    libpq conninfo or URL (default: PG* environment)\n"
             "  --bind EP        ROUTER endpoint (default tcp://*:5555 with --cert,\n"
             "                   tcp://127.0.0.1:5555 without)\n"
             "  --lease SEC      reissue a unit not acknowledged within SEC s (default 120)\n"
             "  --heartbeat MS   heartbeat interval, liveness 3 (default 1000)\n"
             "  --quiet          no progress lines on stderr\n"
             "  --min-workers N  issue no unit before N workers have joined (default 0)\n"
             "  --cert FILE      the broker's certificate (resil keygen broker NAME):\n"
             "                   CURVE on its socket, peers checked against --allow\n"
             "  --allow DIR      the public certificates of the workers and collectors\n"
             "                   let in (their role is in each certificate)\n"
             "  --insecure       bind a non-loopback endpoint without keys (anyone who\n"
             "                   reaches it can join the study)\n"
             "  --lease-secret FILE  the lease secret (64 hex digits, a file only its owner\n"
             "                   reads) instead of a random one per run, so that results\n"
             "                   leased before a restart are still accepted\n"
             "  --metrics ADDR   serve Prometheus metrics at http://ADDR/metrics\n"
             "                   (HOST:PORT, or :PORT for every interface)\n"
             "  --help, --version\n"
             "\n"
             "exit codes: 0 study complete and summarised (serving: stopped), 1 bad input\n"
             "            or usage (serving: another broker serves the queue), 2 database\n"
             "            error, 3 internal error, 4 interrupted (a study file's run)\n");
}

int main (int argc, char **argv)
{
    log_init ("broker", RLOG_INFO);
    broker_args_t args;
    broker_args_defaults (&args);
    static const struct option opts[] = {
        {"db", required_argument, NULL, 'd'},
        {"bind", required_argument, NULL, 'b'},
        {"lease", required_argument, NULL, 'l'},
        {"heartbeat", required_argument, NULL, 'H'},
        {"quiet", no_argument, NULL, 'q'},
        {"min-workers", required_argument, NULL, 'm'},
        TRUST_LONG_OPTIONS,
        {"lease-secret", required_argument, NULL, 'S'},
        {"metrics", required_argument, NULL, 'M'},
        {"help", no_argument, NULL, 'h'},
        {"version", no_argument, NULL, 'V'},
        {NULL, 0, NULL, 0},
    };
    int c;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        char *end = NULL;
        switch (c) {
        case 'd': args.db_conninfo = optarg; break;
        case 'b': args.bind = optarg; break;
        case 'l':
            args.lease_s = strtod (optarg, &end);
            if (!end || *end || !(args.lease_s > 0)) {
                fprintf (stderr, "resil-broker: --lease: must be a positive number of seconds, got '%s'\n", optarg);
                return 1;
            }
            break;
        case 'H': {
            long v = strtol (optarg, &end, 10);
            if (!end || *end || v <= 0 || v > 3600000) {
                fprintf (stderr, "resil-broker: --heartbeat: must be 1..3600000 ms, got '%s'\n", optarg);
                return 1;
            }
            args.heartbeat_ms = (uint32_t) v;
            break;
        }
        case 'q': args.quiet = 1; break;
        case 'm': {
            long v = strtol (optarg, &end, 10);
            if (!end || *end || v < 0 || v > 100000) {
                fprintf (stderr, "resil-broker: --min-workers: must be 0..100000, got '%s'\n", optarg);
                return 1;
            }
            args.min_workers = (uint32_t) v;
            break;
        }
        case 'S': args.lease_secret = optarg; break;
        case 'M': args.metrics = optarg; break;
        case 'h': s_usage (stdout); return 0;
        case 'V': printf ("resil-broker %s\n", RESIL_VERSION); return 0;
        default:
            if (trust_option (&args.trust, c, optarg))
                break;
            s_usage (stderr);
            return 1;
        }
    }
    if (optind < argc - 1) {
        fprintf (stderr, "resil-broker: expected at most one STUDY.json\n");
        s_usage (stderr);
        return 1;
    }
    args.study_path = optind == argc - 1 ? argv[optind] : NULL;
    return broker_run (&args);
}
