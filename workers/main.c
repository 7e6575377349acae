/*
 * resil-worker - a stateless worker that runs the episode units a broker
 * leases it. Argument parsing only; the program is worker_run (worker.c).
 */
#include "worker.h"
#include "log.h"

#include <czmq.h>
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil-worker --broker EP [--credit N] [--name NAME] [--max-retries N]\n"
             "                    [--heartbeat MS] [--cert FILE --broker-key FILE] [--drain]\n"
             "\n"
             "Connects to a resil-broker, learns the study and the collector from it,\n"
             "fetches the study blob once and runs the episode units it is given.\n"
             "\n"
             "  --broker EP       broker endpoint, e.g. tcp://host:5555 (required)\n"
             "  --credit N        units held at once, the pipeline depth (default 2)\n"
             "  --name NAME       name in logs and results (default host:pid)\n"
             "  --max-retries N   reconnects to a silent broker before giving up\n"
             "                    (default 0 = forever; back-off 1 s doubling to 32 s)\n"
             "  --heartbeat MS    heartbeat until the broker says otherwise (default 1000)\n"
             "  --cert FILE       the worker's certificate (resil keygen worker NAME);\n"
             "                    with it every link uses CURVE\n"
             "  --broker-key FILE the broker's public certificate (with --cert)\n"
             "  --drain           on SIGTERM finish the units held, take no more, then\n"
             "                    leave with exit 0 (a second SIGTERM, or SIGINT, leaves\n"
             "                    at once); without it SIGTERM leaves at once and the\n"
             "                    broker gives the units held to other workers\n"
             "  --help, --version\n"
             "\n"
             "exit codes: 0 the broker said bye (or drained), 1 bad usage, 3 internal error,\n"
             "            4 interrupted, 5 broker unreachable after --max-retries\n");
}

/* --drain: the first SIGTERM drains, a second one (or SIGINT) stops at
 * once, as CZMQ's own handler would. */
static void s_on_signal (int sig)
{
    if (sig == SIGTERM && !worker_drain_requested)
        worker_drain_requested = 1;
    else
        zsys_interrupted = 1;
}

static int s_parse_u32 (const char *opt, const char *s, uint32_t min, uint32_t *out)
{
    char *end = NULL;
    long long v = strtoll (s, &end, 10);
    if (!end || *end || v < (long long) min || v > 1000000000LL) {
        fprintf (stderr, "resil-worker: %s: must be an integer >= %u, got '%s'\n", opt, min, s);
        return -1;
    }
    *out = (uint32_t) v;
    return 0;
}

int main (int argc, char **argv)
{
    log_init ("worker", RLOG_INFO);
    worker_args_t args;
    worker_args_defaults (&args);
    int drain = 0;
    static const struct option opts[] = {
        {"broker", required_argument, NULL, 'b'},
        {"credit", required_argument, NULL, 'c'},
        {"name", required_argument, NULL, 'n'},
        {"max-retries", required_argument, NULL, 'r'},
        {"heartbeat", required_argument, NULL, 'H'},
        {"drain", no_argument, NULL, 'D'},
        TRUST_LONG_OPTIONS,
        {"help", no_argument, NULL, 'h'},
        {"version", no_argument, NULL, 'V'},
        {NULL, 0, NULL, 0},
    };
    int c;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'b': args.broker = optarg; break;
        case 'c':
            if (s_parse_u32 ("--credit", optarg, 1, &args.credit) != 0)
                return 1;
            break;
        case 'n': args.name = optarg; break;
        case 'r':
            if (s_parse_u32 ("--max-retries", optarg, 0, &args.max_retries) != 0)
                return 1;
            break;
        case 'H':
            if (s_parse_u32 ("--heartbeat", optarg, 1, &args.heartbeat_ms) != 0)
                return 1;
            break;
        case 'D': drain = 1; break;
        case 'h': s_usage (stdout); return 0;
        case 'V': printf ("resil-worker %s\n", RESIL_VERSION); return 0;
        default:
            if (trust_option (&args.trust, c, optarg))
                break;
            s_usage (stderr);
            return 1;
        }
    }
    if (optind != argc || !args.broker) {
        fprintf (stderr, "resil-worker: --broker EP is required and takes no operands\n");
        s_usage (stderr);
        return 1;
    }
    if (drain) {
        /* CZMQ's handler would stop at the first SIGTERM: ours instead.
         * ZSYS_SIGHANDLER=false keeps CZMQ from installing its own when it
         * initialises (zsys_handler_set (NULL) alone does not hold: CZMQ
         * installs it again later). */
        setenv ("ZSYS_SIGHANDLER", "false", 1);
        struct sigaction sa;
        memset (&sa, 0, sizeof sa);
        sa.sa_handler = s_on_signal;
        sigemptyset (&sa.sa_mask);
        sigaction (SIGTERM, &sa, NULL);
        sigaction (SIGINT, &sa, NULL);
    }
    return worker_run (&args);
}
