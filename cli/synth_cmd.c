/*
 * synth_cmd.c - `resil synth outages` and `resil synth survey` (see
 * synth_cmd.h): the options, the output folder or file, and the counts
 * printed. The snapshots and the survey themselves are synth_outages.h's
 * and synth_survey.h's; storing the area for a later `resil import` is
 * db_store_area's.
 */
#include "synth_cmd.h"
#include "fileio.h"

#include "crs.h"
#include "db.h"
#include "conninfo.h"
#include "nearest.h"
#include "storms.h"
#include "synth.h"
#include "synth_outages.h"
#include "synth_survey.h"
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
             "       resil synth survey  [--preset tiny|city] [--seed N] --out FILE.csv\n"
             "                           [--survey-seed N]\n"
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
             "survey writes the outage-experience survey of the synthetic area's households\n"
             "after all bundled storms (the truth outages, with non-response, recall error\n"
             "and privacy displacement; docs/synthetic.md, \"Survey points\") as the CSV\n"
             "`resil import survey --area AREA --csv FILE.csv` reads: respondent,lon,lat,\n"
             "response (WGS 84; reported hours without power). It is the survey a study on\n"
             "the synthetic area stores by itself; --survey-seed draws another one\n"
             "(default %llu).\n"
             "\n"
             "exit codes: 0 written, 1 bad input or usage, 2 database error,\n"
             "            3 a file could not be written\n",
             (unsigned long long) SYNTH_SURVEY_SEED);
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
static int s_store_area (const char *cmd, const area_t *area, const char *db, const char *data)
{
    char conninfo[4096], err[1024];
    if (cli_conninfo (db, data, conninfo, sizeof conninfo) != 0)
        return SYN_DB;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn) {
        fprintf (stderr, "resil synth %s: %s\n", cmd, err);
        return SYN_DB;
    }
    int32_t id = 0;
    int rc = SYN_OK;
    if (db_migrate (conn, err, sizeof err) != 0
        || db_store_area (conn, area, &id, err, sizeof err) != 0) {
        fprintf (stderr, "resil synth %s: storing area %s: %s\n", cmd, area->name, err);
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
    if (o.store && (rc = s_store_area ("outages", area, o.db, o.data)) != SYN_OK)
        goto done;
    rc = s_write_events (so, area, idx, n_ev, o.out_dir);
done:
    synth_outages_destroy (&so);
    area_destroy (&area);
    return rc;
}

/* ---- survey ---------------------------------------------------------------- */

/* The options of `resil synth survey`. */
typedef struct {
    const char *preset, *out_path, *db, *data;
    uint64_t seed, survey_seed;
    bool store;
} survey_opts_t;

/* A non-negative decimal integer option. 0, or -1 after the message. */
static int s_parse_u64 (const char *opt, const char *arg, uint64_t *v)
{
    char *end;
    errno = 0;
    *v = strtoull (arg, &end, 10);
    if (end == arg || *end || errno == ERANGE || arg[0] == '-') {
        fprintf (stderr, "resil synth survey: %s: must be a non-negative integer, got %s\n", opt,
                 arg);
        return -1;
    }
    return 0;
}

/* Parses the options into o. Returns -1 when they are good, else the exit
 * code (SYN_OK after --help). */
static int s_survey_opts (int argc, char **argv, survey_opts_t *o)
{
    static struct option opts[] = {
        {"preset", required_argument, NULL, 'p'}, {"seed", required_argument, NULL, 's'},
        {"out", required_argument, NULL, 'o'},    {"survey-seed", required_argument, NULL, 'v'},
        {"store-area", no_argument, NULL, 'S'},   {"db", required_argument, NULL, 'd'},
        {"data", required_argument, NULL, 'D'},   {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    memset (o, 0, sizeof *o);
    o->preset = "city";
    o->seed = 7;
    o->survey_seed = SYNTH_SURVEY_SEED;
    o->data = getenv ("RESIL_DATA");
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'p': o->preset = optarg; break;
        case 's':
            if (s_parse_u64 ("--seed", optarg, &o->seed) != 0)
                return SYN_INPUT;
            break;
        case 'v':
            if (s_parse_u64 ("--survey-seed", optarg, &o->survey_seed) != 0)
                return SYN_INPUT;
            break;
        case 'o': o->out_path = optarg; break;
        case 'S': o->store = true; break;
        case 'd': o->db = optarg; break;
        case 'D': o->data = optarg; break;
        case 'h': s_synth_usage (stdout); return SYN_OK;
        default: s_synth_usage (stderr); return SYN_INPUT;
        }
    }
    if (!o->out_path || optind != argc) {
        fprintf (stderr, "resil synth survey: needs --out FILE.csv and no other arguments\n");
        s_synth_usage (stderr);
        return SYN_INPUT;
    }
    return -1;
}

/* Writes the CSV that `resil import survey` reads: respondent,lon,lat,response,
 * lon/lat in WGS 84 to 1e-8 degrees (about a millimetre). 0, or the exit
 * code after the message. */
static int s_write_survey_csv (const area_t *area, const synth_survey_t *sv, const char *path)
{
    char err[512];
    crs_t *crs = crs_open (area->srid, 4326, err, sizeof err);
    if (!crs) {
        fprintf (stderr, "resil synth survey: %s\n", err);
        return SYN_INPUT;
    }
    FILE *f = fopen (path, "w");
    if (!f) {
        fprintf (stderr, "resil synth survey: --out %s: %s\n", path, strerror (errno));
        crs_close (&crs);
        return SYN_WRITE;
    }
    int rc = SYN_OK;
    fprintf (f, "respondent,lon,lat,response\n");
    for (uint32_t i = 0; i < sv->n && rc == SYN_OK; i++) {
        double lon, lat;
        if (!crs_fwd (crs, sv->x[i], sv->y[i], &lon, &lat)) {
            fprintf (stderr, "resil synth survey: respondent %u at (%.2f, %.2f) has no WGS 84 "
                     "position\n", i + 1, sv->x[i], sv->y[i]);
            rc = SYN_INPUT;
        } else
            fprintf (f, "%u,%.8f,%.8f,%.17g\n", i + 1, lon, lat, sv->response[i]);
    }
    if (fclose (f) != 0 && rc == SYN_OK) {
        fprintf (stderr, "resil synth survey: --out %s: %s\n", path, strerror (errno));
        rc = SYN_WRITE;
    }
    crs_close (&crs);
    return rc;
}

/* Respondents whose published point is nearest to a customer point of
 * another feeder than their own (the privacy displacement at work: the
 * import joins each point to the feeder of its nearest customer point).
 * -1 when out of memory. */
static int64_t s_moved_feeder (const area_t *area, const synth_survey_t *sv)
{
    uint32_t *feeder = malloc ((area->n_nodes ? area->n_nodes : 1) * sizeof *feeder);
    nearest_t *nn = nearest_new ();
    int64_t moved = -1;
    if (!feeder || !nn || nearest_reset (nn, area->n_customers, area->cust_x, area->cust_y,
                                         NULL) != 0)
        goto done;
    for (uint32_t v = 0; v < area->n_nodes; v++)
        feeder[v] = UINT32_MAX;
    for (uint32_t f = 0; f < area->n_feeders; f++)
        feeder[area->feeder_root[f]] = f;
    for (uint32_t e = 0; e < area->n_edges; e++)
        feeder[area->edge_to[e]] = area->edge_feeder[e];
    nearest_insert_all (nn);
    moved = 0;
    for (uint32_t i = 0; i < sv->n; i++) {
        uint32_t own = sv->inv_cust[sv->inv[i]];
        uint32_t hit = nearest_query (nn, sv->x[i], sv->y[i]);
        if (feeder[area->cust_node[hit]] != feeder[area->cust_node[own]])
            moved++;
    }
done:
    nearest_destroy (&nn);
    free (feeder);
    return moved;
}

/* The counts printed after the file is written. */
static void s_print_survey (const area_t *area, const survey_opts_t *o, const synth_survey_t *sv)
{
    double sum = 0.0;
    uint32_t zero = 0, hit = 0;
    for (uint32_t i = 0; i < sv->n; i++) {
        sum += sv->response[i];
        zero += sv->response[i] == 0.0;
        hit += sv->inv_truth_h[sv->inv[i]] > 0.0;
    }
    printf ("area: %s\nsrid: %d\nsurvey_seed: %" PRIu64 "\nhouseholds: %" PRIu64
            "\ninvited: %u\nrespondents: %u\nresponse_rate: %.3f\n",
            area->name, (int) area->srid, o->survey_seed, sv->n_households, sv->n_invited, sv->n,
            sv->n_invited ? (double) sv->n / sv->n_invited : 0.0);
    printf ("respondents_out: %u\nzero_answers: %u\nmean_response_h: %.2f\n", hit, zero,
            sv->n ? sum / sv->n : 0.0);
    int64_t moved = s_moved_feeder (area, sv);
    if (moved >= 0)
        printf ("other_feeder: %" PRId64 "\n", moved);
    printf ("out: %s\n", o->out_path);
}

static int s_synth_survey_cmd (int argc, char **argv)
{
    survey_opts_t o;
    int rc = s_survey_opts (argc, argv, &o);
    if (rc >= 0)
        return rc;
    char err[1024];
    area_t *area = synth_area (o.preset, o.seed, err, sizeof err);
    if (!area) {
        fprintf (stderr, "resil synth survey: --preset: %s\n", err);
        return SYN_INPUT;
    }
    synth_survey_t sv;
    memset (&sv, 0, sizeof sv);
    if (synth_survey_bundled (area, o.survey_seed, NULL, &sv, err, sizeof err) != 0) {
        fprintf (stderr, "resil synth survey: %s\n", err);
        rc = SYN_INPUT;
        goto done;
    }
    if (o.store && (rc = s_store_area ("survey", area, o.db, o.data)) != SYN_OK)
        goto done;
    if ((rc = s_write_survey_csv (area, &sv, o.out_path)) != SYN_OK)
        goto done;
    s_print_survey (area, &o, &sv);
    fprintf (stderr, "next: resil import survey --area %s --csv %s\n", area->name, o.out_path);
done:
    synth_survey_free (&sv);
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
    if (!strcmp (argv[1], "survey"))
        return s_synth_survey_cmd (argc - 1, argv + 1);
    fprintf (stderr, "resil synth: unknown kind '%s' (outages, survey)\n", argv[1]);
    return SYN_INPUT;
}
