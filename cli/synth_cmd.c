/*
 * synth_cmd.c - `resil synth outages` (see synth_cmd.h): the options, the
 * output folder, and the counts printed. The snapshots themselves are
 * synth_outages.h's; storing the area for a later `resil import outages`
 * is db_store_area's.
 */
#include "synth_cmd.h"
#include "fileio.h"

#include "db.h"
#include "conninfo.h"
#include "storms.h"
#include "synth.h"
#include "synth_outages.h"
#include "utc.h"

#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

enum { SYN_OK = 0, SYN_INPUT = 1, SYN_DB = 2, SYN_WRITE = 3 };

static void s_synth_usage (FILE *out)
{
    fprintf (out,
             "usage: resil synth outages [--preset tiny|city] [--seed N] --out DIR\n"
             "                           [--events all|NAME,...] [--buffer M]\n"
             "                           [--store-area [--db CONNINFO] [--data DIR]]\n"
             "\n"
             "Writes, for each bundled event, the hourly outage-polygon snapshots a utility\n"
             "would publish for its observed (truth) outage on the synthetic area: one RFC\n"
             "7946 GeoJSON file per hour, polygons in EPSG:4326 with a \"timestamp\", into DIR\n"
             "(created when missing). Feed them to `resil import outages --area AREA`\n"
             "(AREA is printed, synthetic-<preset>-<seed>); --store-area stores the area in\n"
             "the database first, as `resil run` would. Defaults: --preset city --seed 7\n"
             "--events all --buffer 30 (metres around each convex hull).\n"
             "\n"
             "exit codes: 0 written, 1 bad input or usage, 2 database error,\n"
             "            3 a file could not be written\n");
}

/* Resolves --events into indexes of the bundled catalogue, in catalogue
 * order for "all" and in the given order otherwise; a name given twice is
 * refused (its files would be written twice). 0 / -1 with stderr. */
static int s_parse_events (const char *spec, uint32_t *idx, uint32_t *n_out)
{
    uint32_t n = 0, total = storms_count ();
    if (!strcmp (spec, "all")) {
        for (uint32_t i = 0; i < total; i++)
            idx[n++] = i;
        *n_out = n;
        return 0;
    }
    char *copy = strdup (spec), *save = NULL;
    if (!copy)
        return -1;
    for (char *tok = strtok_r (copy, ",", &save); tok; tok = strtok_r (NULL, ",", &save)) {
        int k = storms_find (tok);
        if (k < 0) {
            fprintf (stderr, "resil synth outages: --events: unknown event '%s' (bundled:", tok);
            for (uint32_t i = 0; i < total; i++)
                fprintf (stderr, " %s", storms_name (i));
            fprintf (stderr, ", or all)\n");
            free (copy);
            return -1;
        }
        for (uint32_t j = 0; j < n; j++)
            if (idx[j] == (uint32_t) k) {
                fprintf (stderr, "resil synth outages: --events: '%s' is given twice\n", tok);
                free (copy);
                return -1;
            }
        idx[n++] = (uint32_t) k;
    }
    free (copy);
    if (n == 0) {
        fprintf (stderr, "resil synth outages: --events: no event named\n");
        return -1;
    }
    *n_out = n;
    return 0;
}

/* Stores the area as `resil run` would (db_store_area, keyed by name, so a
 * second call changes nothing). */
static int s_store_area (const area_t *area, const char *db, const char *data)
{
    char conninfo[4096], err[1024];
    if (cli_conninfo (db, data, conninfo, sizeof conninfo) != 0)
        return SYN_DB;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn) {
        fprintf (stderr, "resil synth outages: %s\n", err);
        return SYN_DB;
    }
    int32_t id = 0;
    int rc = SYN_OK;
    if (db_migrate (conn, err, sizeof err) != 0
        || db_store_area (conn, area, &id, err, sizeof err) != 0) {
        fprintf (stderr, "resil synth outages: storing area %s: %s\n", area->name, err);
        rc = SYN_DB;
    } else
        printf ("area_stored: %s (id %d)\n", area->name, (int) id);
    PQfinish (conn);
    return rc;
}

/* The options of `resil synth outages`. */
typedef struct {
    const char *preset, *out_dir, *events, *db, *data;
    uint64_t seed;
    double buffer_m;
    bool store;
} outages_opts_t;

/* The defaults: --preset city --seed 7 --events all --buffer 30, the
 * local cluster under $RESIL_DATA. */
static void s_outages_opts_defaults (outages_opts_t *o)
{
    memset (o, 0, sizeof *o);
    o->preset = "city";
    o->events = "all";
    o->data = getenv ("RESIL_DATA");
    o->seed = 7;
    o->buffer_m = SYNTH_OUTAGES_BUFFER_M;
}

/* Parses the options into o (defaults first). Returns -1 when they are
 * good, else the exit code (SYN_OK after --help). */
static int s_outages_opts (int argc, char **argv, outages_opts_t *o)
{
    static struct option opts[] = {
        {"preset", required_argument, NULL, 'p'}, {"seed", required_argument, NULL, 's'},
        {"out", required_argument, NULL, 'o'},    {"events", required_argument, NULL, 'e'},
        {"buffer", required_argument, NULL, 'b'}, {"store-area", no_argument, NULL, 'S'},
        {"db", required_argument, NULL, 'd'},     {"data", required_argument, NULL, 'D'},
        {"help", no_argument, NULL, 'h'},         {NULL, 0, NULL, 0}};
    s_outages_opts_defaults (o);
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        char *end;
        switch (c) {
        case 'p': o->preset = optarg; break;
        case 's':
            errno = 0;
            o->seed = strtoull (optarg, &end, 10);
            if (end == optarg || *end || errno == ERANGE || optarg[0] == '-') {
                fprintf (stderr, "resil synth outages: --seed: must be a non-negative "
                         "integer, got %s\n", optarg);
                return SYN_INPUT;
            }
            break;
        case 'o': o->out_dir = optarg; break;
        case 'e': o->events = optarg; break;
        case 'b':
            errno = 0;
            o->buffer_m = strtod (optarg, &end);
            if (end == optarg || *end || errno == ERANGE || !(o->buffer_m > 0)
                || !isfinite (o->buffer_m)) {
                fprintf (stderr, "resil synth outages: --buffer: must be a positive number of "
                         "metres, got %s\n", optarg);
                return SYN_INPUT;
            }
            break;
        case 'S': o->store = true; break;
        case 'd': o->db = optarg; break;
        case 'D': o->data = optarg; break;
        case 'h': s_synth_usage (stdout); return SYN_OK;
        default: s_synth_usage (stderr); return SYN_INPUT;
        }
    }
    if (!o->out_dir || optind != argc) {
        fprintf (stderr, "resil synth outages: needs --out DIR and no other arguments\n");
        s_synth_usage (stderr);
        return SYN_INPUT;
    }
    return -1;
}

/* Writes the snapshots of the events idx[0..n_ev-1] and prints a line per
 * event and the totals. Returns the exit code. */
static int s_write_events (synth_outages_t *so, const area_t *area, const uint32_t *idx,
                           uint32_t n_ev, const char *out_dir)
{
    char err[1024];
    uint64_t total_files = 0, total_features = 0;
    for (uint32_t k = 0; k < n_ev; k++) {
        event_t ev;
        memset (&ev, 0, sizeof ev);
        const char *name = storms_name (idx[k]);
        if (storms_event (name, area, &ev, err, sizeof err) != 0) {
            fprintf (stderr, "resil synth outages: %s\n", err);
            return SYN_INPUT;
        }
        synth_outages_report_t r;
        int w = synth_outages_write_event (so, &ev, out_dir, &r, err, sizeof err);
        event_free (&ev);
        if (w != 0) {
            fprintf (stderr, "resil synth outages: %s\n", err);
            return SYN_WRITE;
        }
        char first[32], last[32];
        utc_format (r.first_unix, UTC_ISO_SECONDS, first, sizeof first);
        utc_format (r.last_unix, UTC_ISO_SECONDS, last, sizeof last);
        printf ("event: %s files=%u first=%s last=%s failures=%u polygons=%u features=%" PRIu64
                " peak=%" PRIu64 " peak_hour=%u customer_hours=%" PRIu64 "\n",
                name, r.n_files, first, last, r.n_failed, r.n_polygons, r.n_features,
                r.peak_out, r.peak_hour, r.customer_hours);
        total_files += r.n_files;
        total_features += r.n_features;
    }
    printf ("events: %u\nfiles: %" PRIu64 "\nfeatures: %" PRIu64 "\n", n_ev, total_files,
            total_features);
    fprintf (stderr, "next: resil import outages --area %s %s/*.geojson\n", area->name, out_dir);
    return SYN_OK;
}

static int s_synth_outages_cmd (int argc, char **argv)
{
    outages_opts_t o;
    int rc = s_outages_opts (argc, argv, &o);
    if (rc >= 0)
        return rc;
    uint32_t idx[64], n_ev = 0;
    if (storms_count () > sizeof idx / sizeof idx[0] || s_parse_events (o.events, idx, &n_ev) != 0)
        return SYN_INPUT;

    char err[1024];
    area_t *area = synth_area (o.preset, o.seed, err, sizeof err);
    if (!area) {
        fprintf (stderr, "resil synth outages: --preset: %s\n", err);
        return SYN_INPUT;
    }
    rc = SYN_OK;
    synth_outages_t *so = NULL;
    if (file_mkdirs (o.out_dir) != 0) {
        fprintf (stderr, "resil synth outages: --out %s: %s\n", o.out_dir, strerror (errno));
        rc = SYN_WRITE;
        goto done;
    }
    so = synth_outages_new (area, o.buffer_m, err, sizeof err);
    if (!so) {
        fprintf (stderr, "resil synth outages: %s\n", err);
        rc = SYN_INPUT;
        goto done;
    }
    printf ("area: %s\nsrid: %d\ncustomers: %" PRIu64 "\nout: %s\n", area->name,
            (int) area->srid, area_total_customers (area), o.out_dir);
    if (o.store && (rc = s_store_area (area, o.db, o.data)) != SYN_OK)
        goto done;
    rc = s_write_events (so, area, idx, n_ev, o.out_dir);
done:
    synth_outages_destroy (&so);
    area_destroy (&area);
    return rc;
}

int cmd_synth (int argc, char **argv)
{
    if (argc < 2 || !strcmp (argv[1], "--help") || !strcmp (argv[1], "-h")) {
        s_synth_usage (argc < 2 ? stderr : stdout);
        return argc < 2 ? SYN_INPUT : SYN_OK;
    }
    if (!strcmp (argv[1], "outages"))
        return s_synth_outages_cmd (argc - 1, argv + 1);
    fprintf (stderr, "resil synth: unknown kind '%s' (outages)\n", argv[1]);
    return SYN_INPUT;
}
