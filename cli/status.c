/*
 * status.c - `resil status` (see status.h): one StatusRequest to the
 * broker, its JSON answer printed as tables (or as it is with --json).
 */
#include "status.h"

#include "ask.h"

#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <string.h>

enum { EXIT_OK = 0, EXIT_USAGE = 1, EXIT_NO_ANSWER = 2 };

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil status --broker EP [--cert FILE --broker-key FILE] [--json]\n"
             "\n"
             "Asks a running broker what it is doing and prints its study (progress,\n"
             "episodes per second, ETA), the studies waiting in its queue, each live worker\n"
             "(units held and done, episodes, episodes per second, last heard) and each\n"
             "collector (window, units out, backlog, last commit). A secured broker answers\n"
             "only an operator certificate (resil keygen operator NAME) in its allow-list.\n"
             "\n"
             "  --broker EP       the broker's endpoint, e.g. tcp://broker:5555\n"
             "  --cert FILE       an operator certificate (NAME.key_secret)\n"
             "  --broker-key FILE the broker's public certificate\n"
             "  --json            print the broker's answer as JSON\n"
             "\n"
             "exit codes: 0 answered, 1 usage or keys, 2 no answer within 5 s or refused\n");
}

static double s_num (const json_t *o, const char *k)
{
    return json_number_value (json_object_get (o, k));
}

static const char *s_str (const json_t *o, const char *k)
{
    const char *v = json_string_value (json_object_get (o, k));
    return v ? v : "";
}

static void s_print (const json_t *root)
{
    printf ("broker %s, up %.0f s, %s\n", s_str (root, "broker"), s_num (root, "uptime_s"),
            json_is_true (json_object_get (root, "serving_queue")) ? "serving the queue"
                                                                    : "running one study");
    const json_t *st = json_object_get (root, "study");
    if (json_is_object (st)) {
        const json_t *eta = json_object_get (st, "eta_s");
        char eta_txt[32] = "unknown";
        if (json_is_number (eta))
            snprintf (eta_txt, sizeof eta_txt, "%.0f s", json_number_value (eta));
        double tot = s_num (st, "episodes_total");
        printf ("study %s (%s): %.0f of %.0f episodes (%.1f %%), units %.0f/%.0f, "
                "%.1f episodes/s, ETA %s\n",
                s_str (st, "id"), s_str (st, "name"), s_num (st, "episodes_done"), tot,
                tot > 0 ? 100.0 * s_num (st, "episodes_done") / tot : 0.0,
                s_num (st, "units_done"), s_num (st, "units_total"),
                s_num (st, "episodes_per_s"), eta_txt);
    }
    else
        printf ("no study running\n");
    const json_t *q = json_object_get (root, "queued");
    size_t i;
    const json_t *o;
    if (json_array_size (q) > 0) {
        printf ("\nqueued (next first):\n");
        json_array_foreach (q, i, o)
            printf ("  %-28s %-16s priority %-4.0f submitted %s\n", s_str (o, "id"),
                    s_str (o, "name"), s_num (o, "priority"), s_str (o, "submitted_at"));
    }
    printf ("\n%-28s %6s %8s %12s %12s %10s\n", "WORKER", "HELD", "UNITS", "EPISODES",
            "EPISODES/S", "HEARD_MS");
    json_array_foreach (json_object_get (root, "workers"), i, o)
        printf ("%-28s %6.0f %8.0f %12.0f %12.1f %10.0f\n", s_str (o, "name"),
                s_num (o, "units_held"), s_num (o, "units_done"), s_num (o, "episodes_done"),
                s_num (o, "episodes_per_s"), s_num (o, "last_heard_ms"));
    printf ("\n%-28s %-28s %6s %6s %8s %10s %12s %10s\n", "COLLECTOR", "ENDPOINT", "WINDOW",
            "OUT", "BACKLOG", "COMMIT_MS", "UNITS_STORED", "HEARD_MS");
    json_array_foreach (json_object_get (root, "collectors"), i, o)
        printf ("%-28s %-28s %6.0f %6.0f %8.0f %10.0f %12.0f %10.0f\n", s_str (o, "name"),
                s_str (o, "endpoint"), s_num (o, "window"), s_num (o, "units_out"),
                s_num (o, "backlog"), s_num (o, "commit_ms"), s_num (o, "units_stored"),
                s_num (o, "last_heard_ms"));
}

int cmd_status (int argc, char **argv)
{
    static struct option opts[] = {{"broker", required_argument, NULL, 'b'},
                                   {"json", no_argument, NULL, 'j'},
                                   {"help", no_argument, NULL, 'h'},
                                   TRUST_LONG_OPTIONS,
                                   {NULL, 0, NULL, 0}};
    const char *broker = NULL;
    bool as_json = false;
    trust_args_t targs;
    memset (&targs, 0, sizeof targs);
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'b': broker = optarg; break;
        case 'j': as_json = true; break;
        case 'h': s_usage (stdout); return EXIT_OK;
        default:
            if (trust_option (&targs, c, optarg))
                break;
            s_usage (stderr);
            return EXIT_USAGE;
        }
    }
    if (!broker || optind != argc) {
        s_usage (stderr);
        return EXIT_USAGE;
    }
    Resil__StatusRequest req = RESIL__STATUS_REQUEST__INIT;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_STATUS_REQUEST;
    env.status_request = &req;
    Resil__Envelope *in = cli_ask_broker ("status", broker, &targs, &env,
                                          RESIL__ENVELOPE__BODY_STATUS_REPLY);
    if (!in)
        return EXIT_NO_ANSWER;
    int rc = EXIT_NO_ANSWER;
    json_error_t jerr;
    json_t *root = in->status_reply->json ? json_loads (in->status_reply->json, 0, &jerr) : NULL;
    if (!root)
        fprintf (stderr, "resil status: the broker's answer is not JSON\n");
    else {
        if (as_json)
            printf ("%s\n", in->status_reply->json);
        else
            s_print (root);
        json_decref (root);
        rc = EXIT_OK;
    }
    wire_free (in);
    return rc;
}
