/*
 * import.c - `resil import ...` (see import.h): the command line of the
 * importers. Parsing files is the importers' job (opendss.h, swmm.h,
 * weather.h, survey.h) and storing is db/'s (db.h, db_area.h, catalogue.h,
 * outages.h, db_import.h); what lives here is the options, the order of
 * the calls, and the counts printed.
 */
#include "import.h"
#include "conninfo.h"

#include "catalogue.h"
#include "db.h"
#include "db_area.h"
#include "db_import.h"
#include "errmsg.h"
#include "opendss.h"
#include "outages.h"
#include "storms.h"
#include "survey.h"
#include "swmm.h"
#include "utc.h"
#include "weather.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { IMP_OK = 0, IMP_INPUT = 1, IMP_DB = 2 };

static void s_import_usage (FILE *out)
{
    fprintf (out,
             "usage: resil import opendss --name NAME --srid N [--coord-unit U]\n"
             "                            [--length-unit U] [--underground-default]\n"
             "                            [--allow-outside] [--coords FILE [--coords-srid N]]\n"
             "                            [--require-coords] [--max-unreachable SHARE]\n"
             "                            [--sub-kv KV] [--check] MASTER.dss\n"
             "       resil import swmm --area NAME [--coord-unit U] [--offset X,Y]\n"
             "                         [--pump-map CSV] [--max-pump-distance M]\n"
             "                         [--length-unit U] [--length-column] [--drop-unmapped]\n"
             "                         [--allow-unknown-sections] MODEL.inp\n"
             "       resil import weather --area NAME --event EVENT --start ISO8601 --hours N\n"
             "                            [--field gust|wind10|SHORTNAME] FILE.grib2...\n"
             "       resil import weather --area NAME --event EVENT --start ISO8601 --hours N\n"
             "                            --csv FILE.csv\n"
             "       resil import outages --area NAME [--artifact-limit SHARE]\n"
             "                            [--hold-hours N] [--feeder-share SHARE]\n"
             "                            [--min-feeders N] [--max-gap N] [--min-span N]\n"
             "                            SNAPSHOT.geojson...\n"
             "       resil import survey --area NAME --csv FILE [--response-column NAME]\n"
             "\n"
             "Every subcommand also takes --db CONNINFO and --data DIR as `resil run` does.\n"
             "Units U: m, ft, us-ft or a number of metres. Times: YYYY-MM-DDTHH[:MM[:SS]]\n"
             "with Z, an offset (+02:00) or no zone, meaning UTC. Each import is one\n"
             "transaction and prints what it imported as key: value lines; docs/import.md\n"
             "has the whole path to a study.\n"
             "\n"
             "exit codes: 0 imported, 1 bad input or usage (nothing written),\n"
             "            2 database unreachable or not migratable\n");
}

/* ---- Small parsers ------------------------------------------------------- */

/* Metres per unit: m, ft, us-ft or a positive number. */
static int s_parse_unit (const char *opt, const char *s, double *out)
{
    if (!strcmp (s, "m"))
        *out = 1.0;
    else if (!strcmp (s, "ft"))
        *out = SWMM_FOOT_M;
    else if (!strcmp (s, "us-ft"))
        *out = SWMM_US_SURVEY_FOOT_M;
    else {
        char *end;
        errno = 0;
        double v = strtod (s, &end);
        if (end == s || *end || errno == ERANGE || !(v > 0) || !isfinite (v)) {
            fprintf (stderr, "resil import: %s: must be m, ft, us-ft or a positive number of "
                     "metres, got %s\n", opt, s);
            return -1;
        }
        *out = v;
    }
    return 0;
}

static int s_parse_double (const char *opt, const char *s, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod (s, &end);
    if (end == s || *end || errno == ERANGE || !(v >= lo && v <= hi)) {
        fprintf (stderr, "resil import: %s: must be a number in [%g, %g], got %s\n", opt, lo,
                 hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

static int s_parse_long (const char *opt, const char *s, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol (s, &end, 10);
    if (end == s || *end || errno == ERANGE || v < lo || v > hi) {
        fprintf (stderr, "resil import: %s: must be an integer in %ld..%ld, got %s\n", opt, lo,
                 hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

/* A time YYYY-MM-DDTHH[:MM[:SS]] with Z, an offset or no zone (UTC); a
 * space may replace the T (utc.h's grammar). */
static int s_parse_time (const char *opt, const char *s, int64_t *out)
{
    if (utc_parse (s, 0, out) != 0) {
        fprintf (stderr, "resil import: %s: must be a UTC time YYYY-MM-DDTHH[:MM[:SS]][Z], "
                 "got %s\n", opt, s);
        return -1;
    }
    return 0;
}

/* Area and event names keep to the study spec's set (spec.c). */
static int s_check_name (const char *opt, const char *s)
{
    size_t n = strlen (s);
    bool ok = n >= 1 && n <= 63;
    for (size_t i = 0; ok && i < n; i++)
        ok = isalnum ((unsigned char) s[i]) || s[i] == '_' || s[i] == '.' || s[i] == '-';
    if (!ok || !strcmp (s, "all")) {
        fprintf (stderr, "resil import: %s: must be a name of 1-63 characters from "
                 "A-Za-z0-9_.- (and not \"all\"), got \"%s\"\n", opt, s);
        return -1;
    }
    return 0;
}

/* ---- Database ------------------------------------------------------------ */

static PGconn *s_open_db (const char *db, const char *data, int *code)
{
    PGconn *conn = cli_db_connect ("import", db, data, 1);
    *code = conn ? IMP_OK : IMP_DB;
    return conn;
}

/* ---- Option plumbing ----------------------------------------------------- */

enum { O_DB = 1000, O_DATA, O_HELP };

#define COMMON_OPTS                                                             \
    {"db", required_argument, NULL, O_DB}, {"data", required_argument, NULL, O_DATA}, \
        {"help", no_argument, NULL, O_HELP}

typedef struct {
    const char *db, *data;
} common_t;

/* Handles the options every subcommand shares: 1 when c was one of them,
 * 0 when not, -1 (exit code in *code) for --help and errors. */
static int s_common_opt (int c, common_t *co, int *code)
{
    switch (c) {
    case O_DB: co->db = optarg; return 1;
    case O_DATA: co->data = optarg; return 1;
    case O_HELP: s_import_usage (stdout); *code = IMP_OK; return -1;
    case '?': s_import_usage (stderr); *code = IMP_INPUT; return -1;
    default: return 0;
    }
}

/* The options of a subcommand start unset but for --data, which defaults
 * to $RESIL_DATA; getopt starts again at the subcommand's first option. */
static common_t s_common_begin (void)
{
    optind = 1;
    return (common_t){NULL, getenv ("RESIL_DATA")};
}

enum { OPT_STOP = -2 };

/* The next option that is the subcommand's own, the shared ones handled on
 * the way; -1 after the last, OPT_STOP (exit code in *code) for --help and
 * usage errors. */
static int s_next_opt (int argc, char **argv, const struct option *opts, common_t *co, int *code)
{
    int c;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        int k = s_common_opt (c, co, code);
        if (k < 0)
            return OPT_STOP;
        if (k == 0)
            return c;
    }
    return -1;
}

/* ---- opendss ------------------------------------------------------------- */

static void s_print_opendss (const char *path, const area_t *a, int32_t id, const char *status,
                           const opendss_report_t *r)
{
    printf ("imported: opendss %s\n", path);
    printf ("area: %s\narea_id: %d\nsrid: %d\nstatus: %s\n", a->name, (int) id, (int) a->srid,
            status);
    printf ("files: %u\ncommands: %u\ncoord_rows: %u\nbuses: %u\nbuses_placed: %u\n"
            "lines: %u\nswitches: %u\ntransformers: %u\nseries_devices: %u\nsources: %u\n"
            "loads_defined: %u\nloads_imported: %u\nloads_dropped: %u\n"
            "customers_defined: %" PRIu64 "\ncustomers_imported: %" PRIu64
            "\ncustomers_dropped: %" PRIu64 "\ndisabled: %u\nopen_points: %u\nopened_loops: %u\n"
            "parallel_merged: %u\nself_loops: %u\nunreachable_buses: %u\n"
            "ignored_elements: %u\nignored_commands: %u\nsubstations: %u\n",
            r->files, r->commands, r->coord_rows, r->buses, r->buses_placed, r->lines,
            r->switches, r->transformers, r->series_devices, r->sources, r->loads,
            r->imported_loads, r->dropped_loads, r->customers_defined, r->imported_customers,
            r->dropped_customers, r->disabled, r->open_points, r->opened_loops,
            r->parallel_merged, r->self_loops, r->unreachable_buses, r->ignored_elements,
            r->ignored_commands, r->substations);
    printf ("nodes: %u\ncomponents: %u\n", a->n_nodes, a->n_edges);
    for (int k = 0; k < KIND_COUNT; k++)
        printf ("components_%s: %u\n", comp_kind_name (k), r->edges_by_kind[k]);
    printf ("overhead: %u\nunderground: %u\nfeeders: %u\ncustomer_points: %u\n"
            "customers: %" PRIu64 "\npatches: %u\ndepots: %u\nwarnings: %u\n",
            r->edges_overhead, r->edges_underground, a->n_feeders, a->n_customers,
            area_total_customers (a), a->n_patches, a->n_depots, r->n_warnings);
    for (uint32_t i = 0; i < r->n_warnings && i < OPENDSS_MAX_WARNINGS; i++)
        fprintf (stderr, "resil import: warning: %s\n", r->warning[i]);
}

static int s_import_opendss (int argc, char **argv)
{
    static struct option opts[] = {
        {"name", required_argument, NULL, 'n'},   {"srid", required_argument, NULL, 's'},
        {"coord-unit", required_argument, NULL, 'c'},
        {"length-unit", required_argument, NULL, 'l'},
        {"underground-default", no_argument, NULL, 'u'},
        {"allow-outside", no_argument, NULL, 'O'}, {"coords", required_argument, NULL, 'C'},
        {"check", no_argument, NULL, 'K'}, {"coords-srid", required_argument, NULL, 'S'},
        {"require-coords", no_argument, NULL, 'R'},
        {"max-unreachable", required_argument, NULL, 'M'},
        {"sub-kv", required_argument, NULL, 'V'}, COMMON_OPTS, {NULL, 0, NULL, 0}};
    common_t co = s_common_begin ();
    bool check = false;
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    bool have_srid = false;
    int c, code = IMP_INPUT;
    long srid = 0;
    while ((c = s_next_opt (argc, argv, opts, &co, &code)) >= 0) {
        switch (c) {
        case 'n':
            if (s_check_name ("--name", optarg) != 0)
                return IMP_INPUT;
            o.name = optarg;
            break;
        case 's':
            if (s_parse_long ("--srid", optarg, 1, 999999, &srid) != 0)
                return IMP_INPUT;
            o.srid = (int32_t) srid;
            have_srid = true;
            break;
        case 'c':
            if (s_parse_unit ("--coord-unit", optarg, &o.coord_unit_m) != 0)
                return IMP_INPUT;
            break;
        case 'l':
            if (s_parse_unit ("--length-unit", optarg, &o.default_length_unit_m) != 0)
                return IMP_INPUT;
            break;
        case 'u': o.underground_default = 1; break;
        case 'O': o.allow_outside = 1; break;
        case 'C': o.buscoords = optarg; break;
        case 'K': check = true; break;
        case 'R': o.require_coords = 1; break;
        case 'S':
            if (s_parse_long ("--coords-srid", optarg, 1, 999999, &srid) != 0)
                return IMP_INPUT;
            o.coords_srid = (int32_t) srid;
            break;
        case 'M':
            if (s_parse_double ("--max-unreachable", optarg, 0.0, 1.0, &o.max_unreachable) != 0)
                return IMP_INPUT;
            break;
        case 'V':
            if (s_parse_double ("--sub-kv", optarg, 1e-3, 1e4, &o.sub_kv) != 0)
                return IMP_INPUT;
            break;
        }
    }
    if (c == OPT_STOP)
        return code;
    if (optind != argc - 1 || ((!o.name || !have_srid) && !check)) {
        fprintf (stderr, "resil import opendss: needs --name, --srid and one MASTER.dss\n");
        return IMP_INPUT;
    }
    const char *path = argv[optind];
    char err[1024];
    opendss_report_t rep;
    area_t *a = opendss_import (path, &o, &rep, err, sizeof err);
    if (!a) {
        fprintf (stderr, "resil import opendss: %s\n", err);
        return IMP_INPUT;
    }
    if (check) {
        s_print_opendss (path, a, 0, "checked (not stored)", &rep);
        area_destroy (&a);
        return IMP_OK;
    }
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn) {
        area_destroy (&a);
        return code;
    }
    int32_t id = 0;
    bool unchanged = false;
    code = IMP_INPUT;
    if (db_import_area (conn, a, &id, &unchanged, err, sizeof err) != 0)
        fprintf (stderr, "resil import opendss: %s: %s\n", path, err);
    else {
        s_print_opendss (path, a, id, unchanged ? "unchanged" : "stored", &rep);
        code = IMP_OK;
    }
    area_destroy (&a);
    PQfinish (conn);
    return code;
}

/* ---- swmm ---------------------------------------------------------------- */

static void s_print_swmm (const char *path, const area_t *a, int32_t id, uint32_t replaced,
                        const swmm_report_t *r)
{
    printf ("imported: swmm %s\narea: %s\narea_id: %d\nreplaced_sewer_nodes: %u\n", path,
            a->name, (int) id, replaced);
    printf ("junctions: %u\noutfalls: %u\nstorage: %u\ndividers: %u\nconduits: %u\n"
            "orifices: %u\nweirs: %u\noutlets: %u\npumps: %u\ncoordinates: %u\nvertices: %u\n",
            r->junctions, r->outfalls, r->storage, r->dividers, r->conduits, r->orifices,
            r->weirs, r->outlets, r->pumps, r->coordinates, r->vertices);
    printf ("wet_wells: %u\nvertices_on_pumps: %u\nvertices_unmatched: %u\n"
            "coordinates_unmatched: %u\nnodes_dropped: %u\nsections_skipped: %u\n"
            "length_fallbacks: %u\ntotal_length_m: %.1f\n",
            r->wet_wells, r->vertices_on_pumps, r->vertices_unmatched, r->coordinates_unmatched,
            r->nodes_dropped, r->sections_skipped, r->length_fallbacks, r->total_length_m);
    printf ("pumps_mapped_explicit: %u\npumps_mapped_nearest: %u\npumps_unmapped: %u\n"
            "max_mapped_distance_m: %.1f\n",
            r->pumps_mapped_explicit, r->pumps_mapped_nearest, r->pumps_unmapped,
            r->max_mapped_distance_m);
    printf ("stored_sewer_nodes: %u\nstored_conduits: %u\nstored_vertices: %u\n"
            "stored_pumps: %u\n",
            a->n_sewer_nodes, a->n_conduits, a->n_vertices, a->n_pumps);
    for (uint32_t i = 0; i < r->pumps_unmapped && r->unmapped_names; i++)
        printf ("unmapped_pump: %s (nearest bus %.1f m)\n", r->unmapped_names[i],
                r->unmapped_distance_m[i]);
}

static int s_import_swmm (int argc, char **argv)
{
    static struct option opts[] = {
        {"area", required_argument, NULL, 'a'},
        {"coord-unit", required_argument, NULL, 'c'},
        {"offset", required_argument, NULL, 'o'},
        {"pump-map", required_argument, NULL, 'p'},
        {"max-pump-distance", required_argument, NULL, 'm'},
        {"length-unit", required_argument, NULL, 'l'},
        {"length-column", no_argument, NULL, 'L'},
        {"drop-unmapped", no_argument, NULL, 'D'},
        {"allow-unknown-sections", no_argument, NULL, 'U'},
        COMMON_OPTS, {NULL, 0, NULL, 0}};
    common_t co = s_common_begin ();
    swmm_opts_t o;
    swmm_opts_defaults (&o);
    const char *area_name = NULL;
    int c, code = IMP_INPUT;
    while ((c = s_next_opt (argc, argv, opts, &co, &code)) >= 0) {
        switch (c) {
        case 'a': area_name = optarg; break;
        case 'c':
            if (s_parse_unit ("--coord-unit", optarg, &o.coord_unit_m) != 0)
                return IMP_INPUT;
            break;
        case 'l':
            if (s_parse_unit ("--length-unit", optarg, &o.length_unit_m) != 0)
                return IMP_INPUT;
            break;
        case 'o': {
            char *end, *end2;
            o.x_offset = strtod (optarg, &end);
            o.y_offset = *end == ',' ? strtod (end + 1, &end2) : NAN;
            if (end == optarg || *end != ',' || *end2 || !isfinite (o.x_offset) ||
                !isfinite (o.y_offset)) {
                fprintf (stderr, "resil import: --offset: must be X,Y in metres, got %s\n",
                         optarg);
                return IMP_INPUT;
            }
            break;
        }
        case 'p': o.pump_map_csv = optarg; break;
        case 'm':
            if (s_parse_double ("--max-pump-distance", optarg, 1e-9, 1e9,
                              &o.max_pump_distance_m) != 0)
                return IMP_INPUT;
            break;
        case 'L': o.length_source = SWMM_LENGTH_COLUMN; break;
        case 'D': o.unmapped = SWMM_UNMAPPED_DROP; break;
        case 'U': o.allow_unknown_sections = true; break;
        }
    }
    if (c == OPT_STOP)
        return code;
    if (optind != argc - 1 || !area_name) {
        fprintf (stderr, "resil import swmm: needs --area and one MODEL.inp\n");
        return IMP_INPUT;
    }
    const char *path = argv[optind];
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn)
        return code;
    char err[1024];
    area_t *a = NULL;
    int32_t id = 0;
    uint32_t replaced = 0;
    swmm_report_t rep;
    memset (&rep, 0, sizeof rep);
    code = IMP_INPUT;
    /* The area keeps its name and id and its sewer rows are replaced, all
     * in one transaction: a failed import leaves the old sewer in place. */
    if (db_import_begin (conn, area_name, &id, err, sizeof err) != 0 ||
        db_load_area (conn, area_name, &a, &id, err, sizeof err) != 0)
        goto fail;
    replaced = a->n_sewer_nodes;
    area_drop_sewer (a);
    if (swmm_import (path, &o, a, &rep, err, sizeof err) != 0) {
        char why[1024];
        snprintf (why, sizeof why, "%s", err);
        if (rep.pumps_unmapped > 0)
            err_set (err, sizeof err, "%.900s (use --max-pump-distance, --pump-map or "
                     "--drop-unmapped)", why);
        goto fail;
    }
    if (db_import_replace_sewer (conn, id, a, err, sizeof err) != 0 ||
        db_import_commit (conn, err, sizeof err) != 0)
        goto fail;
    s_print_swmm (path, a, id, replaced, &rep);
    swmm_report_free (&rep);
    area_destroy (&a);
    PQfinish (conn);
    return IMP_OK;
fail:
    db_import_rollback (conn);
    fprintf (stderr, "resil import swmm: %s\n", err);
    swmm_report_free (&rep);
    area_destroy (&a);
    PQfinish (conn);
    return code;
}

/* ---- weather ------------------------------------------------------------- */

/* The counts of an imported event: its window, its gust range and mean,
 * and the observed hours a curation gave it. */
static void s_print_weather (const char *path, const area_t *a, const char *source,
                             const event_t *ev, uint32_t n_observed)
{
    size_t n = (size_t) ev->n_hours * ev->n_patches;
    double lo = INFINITY, hi = -INFINITY, sum = 0;
    for (size_t i = 0; i < n; i++) {
        double g = ev->gust[i];
        lo = g < lo ? g : lo;
        hi = g > hi ? g : hi;
        sum += g;
    }
    char t0[32], t1[32];
    utc_format (ev->start_unix, UTC_ISO_SECONDS, t0, sizeof t0);
    utc_format (ev->start_unix + 3600 * (int64_t) (ev->n_hours - 1), UTC_ISO_SECONDS, t1,
                sizeof t1);
    printf ("imported: weather %s\narea: %s\nevent: %s\nsource: %s\nfirst_hour: %s\n"
            "last_hour: %s\nhours: %u\npatches: %u\nvalues: %zu\ngust_min: %.2f\n"
            "gust_mean: %.2f\ngust_max: %.2f\nwind_typed: %s\nobserved_hours: %u\n",
            path, a->name, ev->name, source, t0, t1, ev->n_hours, ev->n_patches, n, lo,
            n ? sum / (double) n : 0.0, hi, storms_wind_typed (ev) ? "yes" : "no", n_observed);
}

static int s_import_weather (int argc, char **argv)
{
    static struct option opts[] = {
        {"area", required_argument, NULL, 'a'},  {"event", required_argument, NULL, 'e'},
        {"start", required_argument, NULL, 's'}, {"hours", required_argument, NULL, 'h'},
        {"field", required_argument, NULL, 'f'}, {"csv", required_argument, NULL, 'c'},
        COMMON_OPTS, {NULL, 0, NULL, 0}};
    common_t co = s_common_begin ();
    const char *area_name = NULL, *event = NULL, *field = "gust", *csv = NULL;
    int64_t start = 0;
    bool have_start = false;
    long hours = 0;
    int c, code = IMP_INPUT;
    while ((c = s_next_opt (argc, argv, opts, &co, &code)) >= 0) {
        switch (c) {
        case 'a': area_name = optarg; break;
        case 'e':
            if (s_check_name ("--event", optarg) != 0)
                return IMP_INPUT;
            event = optarg;
            break;
        case 's':
            if (s_parse_time ("--start", optarg, &start) != 0)
                return IMP_INPUT;
            have_start = true;
            break;
        case 'h':
            if (s_parse_long ("--hours", optarg, 1, 24 * 366, &hours) != 0)
                return IMP_INPUT;
            break;
        case 'f': field = optarg; break;
        case 'c': csv = optarg; break;
        }
    }
    if (c == OPT_STOP)
        return code;
    int n_files = argc - optind;
    if (!area_name || !event || !have_start || hours == 0 || (csv && n_files > 0) ||
        (!csv && n_files == 0)) {
        fprintf (stderr, "resil import weather: needs --area, --event, --start, --hours and "
                 "either GRIB2 files or --csv FILE\n");
        return IMP_INPUT;
    }
    weather_field_t wf = WEATHER_NAMED;
    int known = weather_field_from_name (field);
    if (known >= 0)
        wf = (weather_field_t) known;
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn)
        return code;
    char err[1024];
    area_t *a = NULL;
    int32_t id = 0;
    event_t ev;
    memset (&ev, 0, sizeof ev);
    code = IMP_INPUT;
    if (db_load_area (conn, area_name, &a, &id, err, sizeof err) != 0)
        goto fail;
    int rc = csv ? weather_csv (csv, a, start, (uint32_t) hours, &ev, err, sizeof err)
                 : weather_grib_files ((const char *const *) argv + optind, (size_t) n_files,
                                       wf, wf == WEATHER_NAMED ? field : NULL, a, start,
                                       (uint32_t) hours, &ev, err, sizeof err);
    if (rc != 0)
        goto fail;
    snprintf (ev.name, sizeof ev.name, "%s", event);
    char detail[1024];
    if (csv)
        snprintf (detail, sizeof detail, "csv %s", csv);
    else {
        snprintf (detail, sizeof detail, "field %s, %d file%s from %s", field, n_files,
                  n_files == 1 ? "" : "s", argv[optind]);
    }
    if (catalogue_store_event (conn, id, &ev, csv ? "csv" : "grib2", detail, NULL, err,
                               sizeof err) != 0)
        goto fail;
    /* What was stored, read back: the observed half a curation gave it. */
    bool has_weather = false;
    event_t back;
    if (catalogue_load_event (conn, id, event, &back, &has_weather, err, sizeof err) != 0)
        goto fail;
    s_print_weather (csv ? csv : argv[optind], a, csv ? "csv" : "grib2", &ev, back.n_observed);
    event_free (&back);
    event_free (&ev);
    area_destroy (&a);
    PQfinish (conn);
    return IMP_OK;
fail:
    fprintf (stderr, "resil import weather: %s\n", err);
    event_free (&ev);
    area_destroy (&a);
    PQfinish (conn);
    return code;
}

/* ---- outages ------------------------------------------------------------- */

static int s_import_outages (int argc, char **argv)
{
    static struct option opts[] = {
        {"area", required_argument, NULL, 'a'},
        {"artifact-limit", required_argument, NULL, 'l'},
        {"hold-hours", required_argument, NULL, 'H'},
        {"feeder-share", required_argument, NULL, 'f'},
        {"min-feeders", required_argument, NULL, 'F'},
        {"max-gap", required_argument, NULL, 'g'},
        {"min-span", required_argument, NULL, 's'},
        COMMON_OPTS, {NULL, 0, NULL, 0}};
    common_t co = s_common_begin ();
    outages_options_t o;
    outages_options_defaults (&o);
    const char *area_name = NULL;
    int c, code = IMP_INPUT;
    long hold = 0, v = 0;
    while ((c = s_next_opt (argc, argv, opts, &co, &code)) >= 0) {
        switch (c) {
        case 'a': area_name = optarg; break;
        case 'l':
            if (s_parse_double ("--artifact-limit", optarg, 0, 1, &o.curate.artifact_share) != 0)
                return IMP_INPUT;
            break;
        case 'H':
            if (s_parse_long ("--hold-hours", optarg, 0, 1000, &hold) != 0)
                return IMP_INPUT;
            o.hold_hours = (uint32_t) hold;
            break;
        /* The curation rules' parameters (curate.h, docs/curation.md): a
         * single-feeder circuit such as EPRI J1 needs --min-feeders 1, since
         * MODEL.md's default of 2 feeders over can never hold on it. */
        case 'f':
            if (s_parse_double ("--feeder-share", optarg, 0, 1, &o.curate.feeder_share) != 0)
                return IMP_INPUT;
            break;
        case 'F':
            if (s_parse_long ("--min-feeders", optarg, 1, 1000000, &v) != 0)
                return IMP_INPUT;
            o.curate.min_feeders = (uint32_t) v;
            break;
        case 'g':
            if (s_parse_long ("--max-gap", optarg, 0, 1000, &v) != 0)
                return IMP_INPUT;
            o.curate.max_gap = (uint32_t) v;
            break;
        case 's':
            if (s_parse_long ("--min-span", optarg, 1, 24 * 366, &v) != 0)
                return IMP_INPUT;
            o.curate.min_span = (uint32_t) v;
            break;
        }
    }
    if (c == OPT_STOP)
        return code;
    if (!area_name || optind >= argc) {
        fprintf (stderr, "resil import outages: needs --area and at least one "
                 "SNAPSHOT.geojson\n");
        return IMP_INPUT;
    }
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn)
        return code;
    char err[1024];
    outages_report_t rep;
    memset (&rep, 0, sizeof rep);
    /* outages.h runs its own transaction, and a trigger of
     * schemas/005_catalogue.sql carries the curated events into the
     * catalogue inside it. */
    if (outages_import_geojson (conn, area_name, (const char *const *) argv + optind,
                                (size_t) (argc - optind), &o, &rep, err, sizeof err) != 0) {
        fprintf (stderr, "resil import outages: %s\n", err);
        PQfinish (conn);
        return IMP_INPUT;
    }
    printf ("imported: outages (%d file%s)\narea: %s\n", argc - optind,
            argc - optind == 1 ? "" : "s", area_name);
    outages_report_print (&rep, stdout);
    int rc = IMP_OK;
    if (db_import_print_curated (conn, area_name, stdout, err, sizeof err) != 0) {
        fprintf (stderr, "resil import outages: %s\n", err);
        rc = IMP_DB;
    }
    PQfinish (conn);
    return rc;
}

/* ---- survey -------------------------------------------------------------- */

static int s_import_survey (int argc, char **argv)
{
    static struct option opts[] = {
        {"area", required_argument, NULL, 'a'}, {"csv", required_argument, NULL, 'c'},
        {"response-column", required_argument, NULL, 'r'}, COMMON_OPTS, {NULL, 0, NULL, 0}};
    common_t co = s_common_begin ();
    const char *area_name = NULL, *csv = NULL, *resp = "response";
    int c, code = IMP_INPUT;
    while ((c = s_next_opt (argc, argv, opts, &co, &code)) >= 0) {
        switch (c) {
        case 'a': area_name = optarg; break;
        case 'c': csv = optarg; break;
        case 'r': resp = optarg; break;
        }
    }
    if (c == OPT_STOP)
        return code;
    if (!area_name || !csv || optind != argc) {
        fprintf (stderr, "resil import survey: needs --area and --csv FILE\n");
        return IMP_INPUT;
    }
    char err[1024];
    survey_t pts = {0};
    if (survey_read_csv (csv, resp, &pts, err, sizeof err) != 0) {
        fprintf (stderr, "resil import survey: %s\n", err);
        survey_free (&pts);
        return IMP_INPUT;
    }
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn) {
        survey_free (&pts);
        return code;
    }
    db_survey_summary_t sum;
    if (db_import_survey (conn, area_name, &pts, csv, &sum, err, sizeof err) != 0) {
        fprintf (stderr, "resil import survey: %s: %s\n", csv, err);
        code = IMP_INPUT;
    } else {
        printf ("imported: survey %s\narea: %s\ncoordinates: %s\npoints: %ld\njoined: %ld\n"
                "feeders: %ld\nmax_distance_m: %s\noutside_patches: %ld\n",
                csv, area_name, pts.geo ? "lon/lat (EPSG:4326)" : "x/y (area SRID)", sum.points,
                sum.joined, sum.feeders, sum.max_distance_m, sum.outside_patches);
        code = IMP_OK;
    }
    survey_free (&pts);
    PQfinish (conn);
    return code;
}

/* ---- dispatch ------------------------------------------------------------ */

int cmd_import (int argc, char **argv)
{
    if (argc < 2) {
        s_import_usage (stderr);
        return IMP_INPUT;
    }
    const char *sub = argv[1];
    if (!strcmp (sub, "--help") || !strcmp (sub, "-h")) {
        s_import_usage (stdout);
        return IMP_OK;
    }
    if (!strcmp (sub, "opendss"))
        return s_import_opendss (argc - 1, argv + 1);
    if (!strcmp (sub, "swmm"))
        return s_import_swmm (argc - 1, argv + 1);
    if (!strcmp (sub, "weather"))
        return s_import_weather (argc - 1, argv + 1);
    if (!strcmp (sub, "outages"))
        return s_import_outages (argc - 1, argv + 1);
    if (!strcmp (sub, "survey"))
        return s_import_survey (argc - 1, argv + 1);
    fprintf (stderr, "resil import: unknown kind '%s' (opendss, swmm, weather, outages, "
             "survey)\n", sub);
    return IMP_INPUT;
}
