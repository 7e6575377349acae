/*
 * bench_worker_rss.c - a worker's memory over a long run, in process: the
 * worker's own compute thread (runner_actor, workers/runner.h) is handed a
 * study blob and then one unit after another, and each packed result is
 * dropped, as the worker drops it once sent. Prints the process's resident
 * set (VmRSS) and peak (VmHWM, from /proc/self/status) after 10^3, 10^4,
 * 10^5, ... episodes, so growth shows as a rising column. Not a test.
 *
 *   bench_worker_rss [EPISODES [PRESET [UNIT [CONFIGS]]]]
 *   defaults: 100000 city 50 1
 *
 * The study is every bundled event on the synthetic PRESET area (seed 7)
 * with CONFIGS configurations (1: the reference; 2 adds criticality
 * repairs); units come 100 at a time from each (event, configuration)
 * pair in turn, so the runner's damage-sampler cache fills, evicts and
 * rebuilds as a worker's does over a long study.
 */
#include "runner.h"
#include "compile.h"
#include "spec.h"
#include "study.h"
#include "wire.h"

#include <czmq.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Units in a row of one (event, configuration) pair. */
#define BENCH_RUN 100

static double s_now_s (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + 1e-9 * (double) ts.tv_nsec;
}

/* VmRSS and VmHWM of this process in KiB (0 when /proc cannot be read). */
static void s_rss (long *rss, long *hwm)
{
    *rss = *hwm = 0;
    FILE *f = fopen ("/proc/self/status", "r");
    if (!f)
        return;
    char line[256];
    while (fgets (line, sizeof line, f)) {
        if (!strncmp (line, "VmRSS:", 6))
            *rss = strtol (line + 6, NULL, 10);
        else if (!strncmp (line, "VmHWM:", 6))
            *hwm = strtol (line + 6, NULL, 10);
    }
    fclose (f);
}

/* The study blob of the benchmark's study. 0 / -1 with err. */
static int s_make_blob (const char *preset, uint32_t unit, int configs, study_t *s,
                        uint32_t *n_events_out, uint8_t **blob, size_t *len, uint8_t hash[32],
                        char *err, size_t err_len)
{
    char json[1024];
    snprintf (json, sizeof json,
              "{\"name\": \"bench-worker-rss\", \"seed\": 1, \"episodes\": 1000000, "
              "\"unit_episodes\": %u, \"area\": {\"generator\": \"synthetic\", "
              "\"preset\": \"%s\", \"seed\": 7}, \"events\": [\"all\"], \"configs\": "
              "[{\"name\": \"reference\"}%s]}",
              unit, preset, configs > 1 ? ", {\"name\": \"crit\", \"policy\": \"criticality\"}" : "");
    if (spec_parse_string (json, s, err, err_len) != 0)
        return -1;
    area_t *area = NULL;
    event_t *events = NULL;
    uint32_t n_events = 0;
    if (study_compile (s, NULL, &area, &events, &n_events, err, err_len) != 0)
        return -1;
    int rc = wire_study_pack (s, area, events, n_events, blob, len, hash, err, err_len);
    *n_events_out = n_events;
    for (uint32_t i = 0; i < n_events; i++)
        event_free (&events[i]);
    free (events);
    area_destroy (&area);
    return rc;
}

int main (int argc, char **argv)
{
    uint64_t episodes = argc > 1 ? strtoull (argv[1], NULL, 10) : 100000;
    const char *preset = argc > 2 ? argv[2] : "city";
    uint32_t unit = argc > 3 ? (uint32_t) strtoul (argv[3], NULL, 10) : 50;
    int configs = argc > 4 ? atoi (argv[4]) : 1;
    if (episodes == 0 || unit == 0 || configs < 1 || configs > 2) {
        fprintf (stderr, "usage: bench_worker_rss [EPISODES [PRESET [UNIT [CONFIGS 1|2]]]]\n");
        return 2;
    }
    char err[1024];
    study_t s;
    memset (&s, 0, sizeof s);
    uint8_t *blob = NULL, hash[32];
    size_t len = 0;
    uint32_t n_events = 0;
    if (s_make_blob (preset, unit, configs, &s, &n_events, &blob, &len, hash, err, sizeof err)
        != 0) {
        fprintf (stderr, "bench_worker_rss: %s\n", err);
        return 1;
    }
    zactor_t *runner = zactor_new (runner_actor, (void *) "bench");
    runner_reply_t rep;
    double t0 = s_now_s ();
    if (!runner || runner_send_study (zactor_sock (runner), blob, len, hash) != 0
        || runner_recv (zactor_sock (runner), &rep, NULL) != 0 || !rep.ok) {
        fprintf (stderr, "bench_worker_rss: the runner refused the study: %s\n",
                 runner ? rep.reason : "no actor");
        return 1;
    }
    long rss, hwm;
    s_rss (&rss, &hwm);
    printf ("study %s: %u events x %d configs, units of %u; ready in %.2f s, RSS %.1f MiB\n",
            preset, n_events, configs, unit, s_now_s () - t0, rss / 1024.0);
    printf ("%12s %10s %12s %12s\n", "episodes", "seconds", "VmRSS MiB", "VmHWM MiB");
    uint64_t done = 0, next_mark = 1000;
    uint32_t pairs = n_events * (uint32_t) configs;
    t0 = s_now_s ();
    for (uint64_t k = 0; done < episodes; k++) {
        runner_unit_t u;
        memset (&u, 0, sizeof u);
        u.unit_id = k + 1;
        snprintf (u.study_id, sizeof u.study_id, "%s", rep.study_id);
        /* Runs of RUN units of one pair, then the next pair, as the broker
         * issues them (units in id order). */
        uint64_t run = k / BENCH_RUN, pair = run % pairs;
        u.event = (uint32_t) pair / (uint32_t) configs;
        u.config = (uint32_t) pair % (uint32_t) configs;
        u.episode_start =
            (uint32_t) (((run / pairs) * BENCH_RUN + k % BENCH_RUN) * unit % (1000000 - unit));
        u.episode_count = unit;
        zframe_t *result = NULL;
        runner_reply_t r;
        if (runner_send_unit (zactor_sock (runner), &u) != 0 || runner_recv (zactor_sock (runner), &r, &result) != 0
            || !r.ok) {
            fprintf (stderr, "bench_worker_rss: unit %" PRIu64 " failed: %s\n", u.unit_id,
                     r.reason);
            zframe_destroy (&result);
            break;
        }
        zframe_destroy (&result);
        done += unit;
        if (done >= next_mark || done >= episodes) {
            s_rss (&rss, &hwm);
            printf ("%12" PRIu64 " %10.1f %12.1f %12.1f\n", done, s_now_s () - t0, rss / 1024.0,
                    hwm / 1024.0);
            fflush (stdout);
            while (next_mark <= done)
                next_mark *= 10;
        }
    }
    zactor_destroy (&runner);
    study_clear (&s);
    return done >= episodes ? 0 : 1;
}
