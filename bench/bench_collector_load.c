/*
 * bench_collector_load.c - the collector's load generator: records the UnitResult
 * frames a real run's workers push, then replays them at full speed into
 * one or more real collectors, so that the collector's ingest capacity is
 * measured apart from the workers' (bench/collector_load.sh drives it).
 *
 *   bench_collector_load record --listen EP --forward EP --out FILE
 *       binds a PULL socket at --listen (the endpoint a collector
 *       advertises to workers with --advertise), appends every frame to
 *       FILE and forwards it unchanged to the collector's real --bind
 *       endpoint, until SIGINT/SIGTERM.
 *   bench_collector_load replay --in FILE --to EP [--to EP ...]
 *       pushes every recorded frame, in order, to the collectors at the
 *       --to endpoints (one PUSH socket connected to all of them, so
 *       ZeroMQ deals the frames round-robin), waits until all are handed
 *       to the network, and prints the frame count and the send time.
 *
 * FILE is a sequence of records: a 4-byte little-endian length, then the
 * frame's bytes (one serialized resil.Envelope). Frames are replayed as
 * they were received, so the collector checks and stores them exactly as
 * it would a worker's: the exactly-once rules are the real ones.
 */
#include "errmsg.h"
#include "fileio.h"
#include "vec.h"

#include <czmq.h>
#include <errno.h>
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_TO 8

static void s_usage (void)
{
    fprintf (stderr,
             "usage: bench_collector_load record --listen EP --forward EP --out FILE\n"
             "       bench_collector_load replay --in FILE --to EP [--to EP ...]\n");
}

static int s_put_u32 (FILE *f, uint32_t v)
{
    uint8_t b[4] = {(uint8_t) v, (uint8_t) (v >> 8), (uint8_t) (v >> 16), (uint8_t) (v >> 24)};
    return fwrite (b, 1, 4, f) == 4 ? 0 : -1;
}

static int s_record (const char *listen, const char *forward, const char *out)
{
    FILE *f = fopen (out, "wb");
    if (!f) {
        fprintf (stderr, "bench_collector_load: cannot open %s: %s\n", out, strerror (errno));
        return 1;
    }
    zsock_t *pull = zsock_new_pull (listen);
    zsock_t *push = zsock_new_push (forward);
    if (!pull || !push) {
        fprintf (stderr, "bench_collector_load: cannot bind %s or connect %s\n", listen, forward);
        zsock_destroy (&pull);
        zsock_destroy (&push);
        fclose (f);
        return 1;
    }
    uint64_t frames = 0, bytes = 0;
    int rc = 0;
    while (!zsys_interrupted) {
        zframe_t *fr = zframe_recv (pull);
        if (!fr)
            break;
        size_t n = zframe_size (fr);
        if (n > UINT32_MAX || s_put_u32 (f, (uint32_t) n) != 0 ||
            fwrite (zframe_data (fr), 1, n, f) != n) {
            fprintf (stderr, "bench_collector_load: cannot write %s: %s\n", out, strerror (errno));
            zframe_destroy (&fr);
            rc = 1;
            break;
        }
        frames++;
        bytes += n;
        if (zframe_send (&fr, push, 0) != 0)
            zframe_destroy (&fr);
    }
    if (fclose (f) != 0 && rc == 0) {
        fprintf (stderr, "bench_collector_load: cannot write %s: %s\n", out, strerror (errno));
        rc = 1;
    }
    zsock_destroy (&pull);
    zsock_destroy (&push);
    fprintf (stderr, "bench_collector_load: recorded %" PRIu64 " frames, %" PRIu64 " bytes into %s\n",
             frames, bytes, out);
    return rc;
}

/* Splits the recorded file into frames (pointers into buf). 0 / -1. */
static int s_frames (uint8_t *buf, size_t len, uint8_t ***fr_p, uint32_t **sz_p, size_t *n_p,
                     char *err, size_t err_len)
{
    uint8_t **fr = NULL;
    uint32_t *sz = NULL;
    size_t n = 0, cap_f = 0, cap_s = 0;
    for (size_t at = 0; at < len;) {
        if (len - at < 4) {
            free (fr);
            free (sz);
            return err_fail (err, err_len, "truncated length at byte %zu", at);
        }
        uint32_t k = (uint32_t) buf[at] | (uint32_t) buf[at + 1] << 8 |
                     (uint32_t) buf[at + 2] << 16 | (uint32_t) buf[at + 3] << 24;
        at += 4;
        if (k > len - at) {
            free (fr);
            free (sz);
            return err_fail (err, err_len, "frame %zu of %u bytes runs past the end", n, k);
        }
        if (VEC_RESERVE (fr, cap_f, n + 1) != 0 || VEC_RESERVE (sz, cap_s, n + 1) != 0) {
            free (fr);
            free (sz);
            return err_fail (err, err_len, "out of memory");
        }
        fr[n] = buf + at;
        sz[n++] = k;
        at += k;
    }
    *fr_p = fr;
    *sz_p = sz;
    *n_p = n;
    return 0;
}

static int s_replay (const char *in, const char *const *to, int n_to)
{
    char err[512];
    size_t len = 0;
    uint8_t *buf = (uint8_t *) file_read (in, &len, err, sizeof err);
    if (!buf) {
        fprintf (stderr, "bench_collector_load: %s\n", err);
        return 1;
    }
    uint8_t **fr = NULL;
    uint32_t *sz = NULL;
    size_t n = 0;
    if (s_frames (buf, len, &fr, &sz, &n, err, sizeof err) != 0) {
        fprintf (stderr, "bench_collector_load: %s: %s\n", in, err);
        free (buf);
        return 1;
    }
    zsock_t *push = zsock_new (ZMQ_PUSH);
    /* Every frame queued, none dropped: the replay is only over when all
     * are on the wire (linger -1), and the queue holds the whole file. */
    zsock_set_sndhwm (push, 0);
    zsock_set_linger (push, -1);
    int rc = 0;
    for (int i = 0; i < n_to; i++)
        if (zsock_connect (push, "%s", to[i]) != 0) {
            fprintf (stderr, "bench_collector_load: cannot connect %s\n", to[i]);
            rc = 1;
        }
    /* Give every connection time to complete, so that round-robin deals
     * over all collectors from the first frame. */
    zclock_sleep (200);
    int64_t t0 = zclock_usecs ();
    for (size_t i = 0; rc == 0 && i < n && !zsys_interrupted; i++) {
        zframe_t *f = zframe_new (fr[i], sz[i]);
        if (!f || zframe_send (&f, push, 0) != 0) {
            zframe_destroy (&f);
            fprintf (stderr, "bench_collector_load: send failed at frame %zu\n", i);
            rc = 1;
        }
    }
    zsock_destroy (&push);
    double s = (double) (zclock_usecs () - t0) / 1e6;
    printf ("replayed %zu frames (%zu bytes) to %d collector%s in %.3f s\n", n, len, n_to,
            n_to == 1 ? "" : "s", s);
    free (fr);
    free (sz);
    free (buf);
    return rc;
}

int main (int argc, char **argv)
{
    if (argc < 2) {
        s_usage ();
        return 2;
    }
    const char *listen = NULL, *forward = NULL, *out = NULL, *in = NULL;
    const char *to[MAX_TO];
    int n_to = 0;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (strcmp (argv[i], "--listen") == 0)
            listen = argv[i + 1];
        else if (strcmp (argv[i], "--forward") == 0)
            forward = argv[i + 1];
        else if (strcmp (argv[i], "--out") == 0)
            out = argv[i + 1];
        else if (strcmp (argv[i], "--in") == 0)
            in = argv[i + 1];
        else if (strcmp (argv[i], "--to") == 0 && n_to < MAX_TO)
            to[n_to++] = argv[i + 1];
        else {
            fprintf (stderr, "bench_collector_load: unknown or repeated option %s\n", argv[i]);
            s_usage ();
            return 2;
        }
    }
    zsys_init ();
    if (strcmp (argv[1], "record") == 0 && listen && forward && out)
        return s_record (listen, forward, out);
    if (strcmp (argv[1], "replay") == 0 && in && n_to > 0)
        return s_replay (in, to, n_to);
    s_usage ();
    return 2;
}
