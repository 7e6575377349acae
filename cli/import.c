/*
 * import.c - `resil import ...` (see import.h): the command line of the
 * importers. Parsing files is the importers' job and storing is db.h /
 * db_area.h / catalogue.h's; what lives here is the options, the one
 * transaction around each import, and the counts printed.
 */
#include "import.h"
#include "conninfo.h"

#include "catalogue.h"
#include "db.h"
#include "db_area.h"
#include "opendss.h"
#include "outages.h"
#include "storms.h"
#include "swmm.h"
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
#include <time.h>

enum { IMP_OK = 0, IMP_INPUT = 1, IMP_DB = 2 };

static void s_import_usage (FILE *out)
{
    fprintf (out,
             "usage: resil import opendss --name NAME --srid N [--coord-unit U]\n"
             "                            [--length-unit U] [--underground-default] MASTER.dss\n"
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
             "Units U: m, ft, us-ft or a number of metres. Times are UTC:\n"
             "YYYY-MM-DDTHH[:MM[:SS]][Z]. Each import is one transaction and prints what it\n"
             "imported as key: value lines; docs/import.md has the whole path to a study.\n"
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

/* A UTC time YYYY-MM-DDTHH[:MM[:SS]][Z] (a space may replace the T). */
static int s_parse_time (const char *opt, const char *s, int64_t *out)
{
    int y, mo, d, h, mi = 0, se = 0, n = 0;
    char sep;
    int k = sscanf (s, "%4d-%2d-%2d%c%2d%n", &y, &mo, &d, &sep, &h, &n);
    const char *rest = s + n;
    if (k == 5 && (sep == 'T' || sep == ' ') && *rest == ':') {
        int m2 = 0;
        if (sscanf (rest, ":%2d%n", &mi, &m2) == 1) {
            rest += m2;
            if (*rest == ':' && sscanf (rest, ":%2d%n", &se, &m2) == 1)
                rest += m2;
        }
    }
    if (*rest == 'Z')
        rest++;
    if (k != 5 || (sep != 'T' && sep != ' ') || *rest || mo < 1 || mo > 12 || d < 1 ||
        d > 31 || h > 23 || mi > 59 || se > 60) {
        fprintf (stderr, "resil import: %s: must be a UTC time YYYY-MM-DDTHH[:MM[:SS]][Z], "
                 "got %s\n", opt, s);
        return -1;
    }
    struct tm tm = {.tm_year = y - 1900, .tm_mon = mo - 1, .tm_mday = d, .tm_hour = h,
                    .tm_min = mi, .tm_sec = se};
    *out = (int64_t) timegm (&tm);
    return 0;
}

static void s_fmt_time (int64_t t, char *buf, size_t len)
{
    time_t tt = (time_t) t;
    struct tm tm;
    gmtime_r (&tt, &tm);
    strftime (buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm);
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
    char conninfo[4096], err[1024];
    *code = IMP_DB;
    if (cli_conninfo (db, data, conninfo, sizeof conninfo) != 0)
        return NULL;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (!conn) {
        fprintf (stderr, "resil import: %s\n", err);
        return NULL;
    }
    if (db_migrate (conn, err, sizeof err) != 0) {
        fprintf (stderr, "resil import: %s\n", err);
        PQfinish (conn);
        return NULL;
    }
    *code = IMP_OK;
    return conn;
}

static int s_sql (PGconn *conn, const char *text, int n, const char *const *vals, char *err,
                size_t err_len)
{
    PGresult *r = PQexecParams (conn, text, n, NULL, vals, NULL, NULL, 0);
    int ok = PQresultStatus (r) == PGRES_COMMAND_OK || PQresultStatus (r) == PGRES_TUPLES_OK;
    if (!ok) {
        snprintf (err, err_len, "%s", PQresultErrorMessage (r));
        err[strcspn (err, "\n")] = '\0';
    }
    PQclear (r);
    return ok ? 0 : -1;
}

static void s_rollback (PGconn *conn)
{
    if (PQtransactionStatus (conn) != PQTRANS_IDLE)
        PQclear (PQexec (conn, "ROLLBACK"));
}

/* Takes the area's row lock for the rest of the transaction, so that two
 * imports onto one area do not interleave. */
static int s_lock_area (PGconn *conn, int32_t area_id, char *err, size_t err_len)
{
    char id[16];
    snprintf (id, sizeof id, "%d", (int) area_id);
    const char *p[1] = {id};
    return s_sql (conn, "SELECT 1 FROM resil.areas WHERE area_id = $1 FOR UPDATE", 1, p, err,
                err_len);
}

/* Opens an import's transaction on a stored area: its id, and its row lock
 * held until COMMIT or ROLLBACK. */
static int s_begin_on_area (PGconn *conn, const char *name, int32_t *id, char *err,
                          size_t err_len)
{
    if (s_sql (conn, "BEGIN", 0, NULL, err, err_len) != 0 ||
        db_area_id (conn, name, id, err, err_len) != 0)
        return -1;
    return s_lock_area (conn, *id, err, err_len);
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

#define SAME_ARR(f, n) ((n) == 0 || memcmp (a->f, b->f, (size_t) (n) * sizeof *a->f) == 0)

/* Whether two areas have the same power graph, customers, patches and
 * depots (the sewer layer aside: swmm import adds it later). */
static bool s_same_power (const area_t *a, const area_t *b)
{
    return a->srid == b->srid && a->n_nodes == b->n_nodes && a->n_edges == b->n_edges &&
           a->n_feeders == b->n_feeders && a->n_customers == b->n_customers &&
           a->n_patches == b->n_patches && a->n_depots == b->n_depots &&
           SAME_ARR (node_x, a->n_nodes) && SAME_ARR (node_y, a->n_nodes) &&
           SAME_ARR (edge_from, a->n_edges) && SAME_ARR (edge_to, a->n_edges) &&
           SAME_ARR (edge_kind, a->n_edges) && SAME_ARR (edge_overhead, a->n_edges) &&
           SAME_ARR (edge_veg, a->n_edges) && SAME_ARR (edge_length, a->n_edges) &&
           SAME_ARR (edge_patch, a->n_edges) && SAME_ARR (edge_feeder, a->n_edges) &&
           SAME_ARR (feeder_root, a->n_feeders) && SAME_ARR (cust_x, a->n_customers) &&
           SAME_ARR (cust_y, a->n_customers) && SAME_ARR (cust_count, a->n_customers) &&
           SAME_ARR (cust_node, a->n_customers) && SAME_ARR (patch_box, 4 * a->n_patches) &&
           SAME_ARR (depot_x, a->n_depots) && SAME_ARR (depot_y, a->n_depots);
}

static void s_print_opendss (const char *path, const area_t *a, int32_t id, const char *status,
                           const opendss_report_t *r)
{
    printf ("imported: opendss %s\n", path);
    printf ("area: %s\narea_id: %d\nsrid: %d\nstatus: %s\n", a->name, (int) id, (int) a->srid,
            status);
    printf ("files: %u\ncommands: %u\ncoord_rows: %u\nbuses: %u\nbuses_without_coords: %u\n"
            "lines: %u\nswitches: %u\ntransformers: %u\nloads: %u\ncustomers_defined: %" PRIu64
            "\ndisabled: %u\nopen_points: %u\nopened_loops: %u\nparallel_merged: %u\n"
            "self_loops: %u\nunreachable_buses: %u\ndropped_loads: %u\n"
            "dropped_customers: %" PRIu64 "\nignored_elements: %u\nignored_commands: %u\n",
            r->files, r->commands, r->coord_rows, r->buses, r->buses_without_coords, r->lines,
            r->switches, r->transformers, r->loads, r->customers_defined, r->disabled,
            r->open_points, r->opened_loops, r->parallel_merged, r->self_loops,
            r->unreachable_buses, r->dropped_loads, r->dropped_customers, r->ignored_elements,
            r->ignored_commands);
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
        {"underground-default", no_argument, NULL, 'u'}, COMMON_OPTS, {NULL, 0, NULL, 0}};
    common_t co = s_common_begin ();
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
        }
    }
    if (c == OPT_STOP)
        return code;
    if (optind != argc - 1 || !o.name || !have_srid) {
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
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn) {
        area_destroy (&a);
        return code;
    }
    /* Importing the same circuit again is harmless ("unchanged"); reusing
     * a name for another network would silently keep the old one, since
     * areas are keyed by name, so it is refused. */
    const char *status = "stored";
    int32_t id = 0;
    area_t *old = NULL;
    code = IMP_INPUT;
    if (s_sql (conn, "BEGIN", 0, NULL, err, sizeof err) != 0)
        goto fail;
    const char *lk[1] = {a->name};
    if (s_sql (conn, "SELECT pg_advisory_xact_lock (1919251308, hashtext ($1))", 1, lk, err,
             sizeof err) != 0)
        goto fail;
    if (db_area_id (conn, a->name, &id, err, sizeof err) == 0) {
        if (db_load_area (conn, a->name, &old, NULL, err, sizeof err) != 0)
            goto fail;
        if (!s_same_power (old, a)) {
            snprintf (err, sizeof err, "area \"%s\" is already stored (area_id %d) with another "
                      "network; choose another --name", a->name, (int) id);
            goto fail;
        }
        status = "unchanged";
    } else if (db_store_area (conn, a, &id, err, sizeof err) != 0)
        goto fail;
    if (s_sql (conn, "COMMIT", 0, NULL, err, sizeof err) != 0)
        goto fail;
    s_print_opendss (path, a, id, status, &rep);
    area_destroy (&old);
    area_destroy (&a);
    PQfinish (conn);
    return IMP_OK;
fail:
    s_rollback (conn);
    fprintf (stderr, "resil import opendss: %s: %s\n", path, err);
    area_destroy (&old);
    area_destroy (&a);
    PQfinish (conn);
    return code;
}

/* ---- swmm ---------------------------------------------------------------- */

/* Removes an area's sewer layer in memory so that swmm_import can attach
 * the new one. The arrays are the ten area_add_sewer allocated (area.h). */
static void s_drop_sewer (area_t *a)
{
    free (a->sewer_x);
    free (a->sewer_y);
    free (a->conduit_from);
    free (a->conduit_to);
    free (a->conduit_length);
    free (a->conduit_vert);
    free (a->vert_x);
    free (a->vert_y);
    free (a->pump_node);
    free (a->pump_power_node);
    a->sewer_x = a->sewer_y = a->conduit_length = a->vert_x = a->vert_y = NULL;
    a->conduit_from = a->conduit_to = a->conduit_vert = a->pump_node = a->pump_power_node = NULL;
    a->n_sewer_nodes = a->n_conduits = a->n_vertices = a->n_pumps = 0;
}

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
    if (s_begin_on_area (conn, area_name, &id, err, sizeof err) != 0 ||
        db_load_area (conn, area_name, &a, &id, err, sizeof err) != 0)
        goto fail;
    replaced = a->n_sewer_nodes;
    s_drop_sewer (a);
    if (swmm_import (path, &o, a, &rep, err, sizeof err) != 0) {
        char why[1024];
        snprintf (why, sizeof why, "%s", err);
        if (rep.pumps_unmapped > 0)
            snprintf (err, sizeof err, "%.900s (use --max-pump-distance, --pump-map or "
                      "--drop-unmapped)", why);
        goto fail;
    }
    char ids[16];
    snprintf (ids, sizeof ids, "%d", (int) id);
    const char *p[1] = {ids};
    if (s_sql (conn, "DELETE FROM resil.sewer_nodes WHERE area_id = $1", 1, p, err,
             sizeof err) != 0 ||
        s_sql (conn, "DELETE FROM resil.conduits WHERE area_id = $1", 1, p, err, sizeof err) != 0 ||
        s_sql (conn, "DELETE FROM resil.pumps WHERE area_id = $1", 1, p, err, sizeof err) != 0 ||
        db_store_area (conn, a, NULL, err, sizeof err) != 0 ||
        s_sql (conn, "COMMIT", 0, NULL, err, sizeof err) != 0)
        goto fail;
    s_print_swmm (path, a, id, replaced, &rep);
    swmm_report_free (&rep);
    area_destroy (&a);
    PQfinish (conn);
    return IMP_OK;
fail:
    s_rollback (conn);
    fprintf (stderr, "resil import swmm: %s\n", err);
    swmm_report_free (&rep);
    area_destroy (&a);
    PQfinish (conn);
    return code;
}

/* ---- weather ------------------------------------------------------------- */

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
    size_t n = (size_t) ev.n_hours * ev.n_patches;
    double lo = INFINITY, hi = -INFINITY, sum = 0;
    for (size_t i = 0; i < n; i++) {
        double g = ev.gust[i];
        lo = g < lo ? g : lo;
        hi = g > hi ? g : hi;
        sum += g;
    }
    char t0[32], t1[32];
    s_fmt_time (ev.start_unix, t0, sizeof t0);
    s_fmt_time (ev.start_unix + 3600 * (int64_t) (ev.n_hours - 1), t1, sizeof t1);
    printf ("imported: weather %s\narea: %s\nevent: %s\nsource: %s\nfirst_hour: %s\n"
            "last_hour: %s\nhours: %u\npatches: %u\nvalues: %zu\ngust_min: %.2f\n"
            "gust_mean: %.2f\ngust_max: %.2f\nwind_typed: %s\nobserved_hours: %u\n",
            csv ? csv : argv[optind], a->name, event, csv ? "csv" : "grib2", t0, t1, ev.n_hours,
            ev.n_patches, n, lo, n ? sum / (double) n : 0.0, hi,
            storms_wind_typed (&ev) ? "yes" : "no", back.n_observed);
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
    const char *p[1] = {area_name};
    PGresult *r = PQexecParams (conn,
                                "SELECT e.name, to_char (e.start_time AT TIME ZONE 'UTC', "
                                "'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"'), e.n_hours, e.obs_peak, "
                                "e.obs_duration, e.obs_auc, c.gust IS NOT NULL "
                                "FROM resil.curated_events e JOIN resil.areas a USING (area_id) "
                                "LEFT JOIN resil.catalogue_events c "
                                "ON c.area_id = e.area_id AND c.name = e.name "
                                "WHERE a.name = $1 ORDER BY e.event_no",
                                1, NULL, p, NULL, NULL, 0);
    int rc = IMP_OK;
    if (PQresultStatus (r) != PGRES_TUPLES_OK) {
        fprintf (stderr, "resil import outages: listing the curated events: %s",
                 PQresultErrorMessage (r));
        rc = IMP_DB;
    } else
        for (int i = 0; i < PQntuples (r); i++)
            printf ("event: %s start=%s hours=%s peak=%s duration=%s auc=%s weather=%s\n",
                    PQgetvalue (r, i, 0), PQgetvalue (r, i, 1), PQgetvalue (r, i, 2),
                    PQgetvalue (r, i, 3), PQgetvalue (r, i, 4), PQgetvalue (r, i, 5),
                    PQgetvalue (r, i, 6)[0] == 't' ? "yes" : "no (run resil import weather)");
    PQclear (r);
    PQfinish (conn);
    return rc;
}

/* ---- survey -------------------------------------------------------------- */

typedef struct {
    size_t n, cap;
    double *x, *y, *r;
} points_t;

static void s_points_free (points_t *p)
{
    free (p->x);
    free (p->y);
    free (p->r);
    memset (p, 0, sizeof *p);
}

static int s_points_add (points_t *p, double x, double y, double r)
{
    if (p->n == p->cap) {
        size_t cap = p->cap ? 2 * p->cap : 256;
        double *nx = realloc (p->x, cap * sizeof *nx);
        if (nx)
            p->x = nx;
        double *ny = realloc (p->y, cap * sizeof *ny);
        if (ny)
            p->y = ny;
        double *nr = realloc (p->r, cap * sizeof *nr);
        if (nr)
            p->r = nr;
        if (!nx || !ny || !nr)
            return -1;
        p->cap = cap;
    }
    p->x[p->n] = x, p->y[p->n] = y, p->r[p->n] = r;
    p->n++;
    return 0;
}

/* Splits a CSV line in place on commas (no quoting: the columns are
 * numbers and plain names); trims spaces. Returns the field count. */
static int s_split_csv (char *line, char **f, int max)
{
    int n = 0;
    line[strcspn (line, "\r\n")] = '\0';
    char *s = line;
    while (n < max) {
        char *e = strchr (s, ',');
        if (e)
            *e = '\0';
        while (isspace ((unsigned char) *s))
            s++;
        size_t len = strlen (s);
        while (len > 0 && isspace ((unsigned char) s[len - 1]))
            s[--len] = '\0';
        f[n++] = s;
        if (!e)
            break;
        s = e + 1;
    }
    return n;
}

static int s_col_index (char **f, int n, const char *a, const char *b)
{
    for (int i = 0; i < n; i++)
        if (!strcasecmp (f[i], a) || (b && !strcasecmp (f[i], b)))
            return i;
    return -1;
}

/* Reads the survey CSV: a header naming lon,lat (or longitude,latitude)
 * or x,y, and the response column; one point per row. *geo tells which. */
static int s_read_survey (const char *path, const char *resp_col, points_t *pts, bool *geo,
                        char *err, size_t err_len)
{
    FILE *f = fopen (path, "r");
    if (!f) {
        snprintf (err, err_len, "%s: cannot open: %s", path, strerror (errno));
        return -1;
    }
    char line[4096];
    char *fld[64];
    int ix = -1, iy = -1, ir = -1, nf = 0, ln = 0, rc = -1;
    while (fgets (line, sizeof line, f)) {
        ln++;
        if (line[strspn (line, " \t\r\n")] == '\0')
            continue;
        nf = s_split_csv (line, fld, 64);
        ix = s_col_index (fld, nf, "lon", "longitude");
        iy = s_col_index (fld, nf, "lat", "latitude");
        *geo = ix >= 0 && iy >= 0;
        if (!*geo) {
            ix = s_col_index (fld, nf, "x", NULL);
            iy = s_col_index (fld, nf, "y", NULL);
        }
        ir = s_col_index (fld, nf, resp_col, NULL);
        break;
    }
    if (ln == 0 || ix < 0 || iy < 0 || ir < 0) {
        snprintf (err, err_len, "%s:%d: the header must name lon,lat (or x,y) and the response "
                  "column \"%s\"", path, ln ? ln : 1, resp_col);
        goto done;
    }
    while (fgets (line, sizeof line, f)) {
        ln++;
        if (line[strspn (line, " \t\r\n")] == '\0')
            continue;
        int n = s_split_csv (line, fld, 64);
        if (n != nf) {
            snprintf (err, err_len, "%s:%d: %d fields, the header has %d", path, ln, n, nf);
            goto done;
        }
        double v[3];
        int idx[3] = {ix, iy, ir};
        for (int k = 0; k < 3; k++) {
            char *end;
            errno = 0;
            v[k] = strtod (fld[idx[k]], &end);
            if (end == fld[idx[k]] || *end || errno == ERANGE || !isfinite (v[k])) {
                snprintf (err, err_len, "%s:%d: \"%s\" is not a finite number", path, ln,
                          fld[idx[k]]);
                goto done;
            }
        }
        if (*geo && (fabs (v[0]) > 180 || fabs (v[1]) > 90)) {
            snprintf (err, err_len, "%s:%d: lon %g, lat %g is not a WGS 84 position", path, ln,
                      v[0], v[1]);
            goto done;
        }
        if (s_points_add (pts, v[0], v[1], v[2]) != 0) {
            snprintf (err, err_len, "%s: out of memory", path);
            goto done;
        }
    }
    if (pts->n == 0) {
        snprintf (err, err_len, "%s: no survey points after the header", path);
        goto done;
    }
    rc = 0;
done:
    fclose (f);
    return rc;
}

static char *s_array_text (const double *v, size_t n)
{
    size_t cap = 8 + n * 26, len = 0;
    char *s = malloc (cap);
    if (!s)
        return NULL;
    s[len++] = '{';
    for (size_t i = 0; i < n; i++)
        len += (size_t) snprintf (s + len, cap - len, i ? ",%.17g" : "%.17g", v[i]);
    snprintf (s + len, cap - len, "}");
    return s;
}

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
    points_t pts = {0};
    bool geo = false;
    if (s_read_survey (csv, resp, &pts, &geo, err, sizeof err) != 0) {
        fprintf (stderr, "resil import survey: %s\n", err);
        s_points_free (&pts);
        return IMP_INPUT;
    }
    PGconn *conn = s_open_db (co.db, co.data, &code);
    if (!conn) {
        s_points_free (&pts);
        return code;
    }
    code = IMP_INPUT;
    int32_t id = 0;
    char ids[16];
    char *ax = s_array_text (pts.x, pts.n), *ay = s_array_text (pts.y, pts.n),
         *ar = s_array_text (pts.r, pts.n);
    PGresult *r = NULL;
    if (!ax || !ay || !ar) {
        snprintf (err, sizeof err, "out of memory");
        goto fail;
    }
    if (s_begin_on_area (conn, area_name, &id, err, sizeof err) != 0)
        goto fail;
    snprintf (ids, sizeof ids, "%d", (int) id);
    const char *p1[1] = {ids};
    const char *p6[6] = {ids, ax, ay, ar, csv, geo ? "t" : "f"};
    /* Replaces the area's points; the feeder is that of the nearest
     * customer point (KNN over the customers' GiST index). */
    if (s_sql (conn, "DELETE FROM resil.survey_points WHERE area_id = $1", 1, p1, err,
             sizeof err) != 0 ||
        s_sql (conn,
             "INSERT INTO resil.survey_points (area_id, point_id, response, source, geom) "
             "SELECT $1, t.i - 1, t.r, $5, CASE WHEN $6::boolean "
             "THEN ST_Transform (ST_SetSRID (ST_MakePoint (t.x, t.y), 4326), a.srid) "
             "ELSE ST_SetSRID (ST_MakePoint (t.x, t.y), a.srid) END "
             "FROM resil.areas a, unnest ($2::float8[], $3::float8[], $4::float8[]) "
             "WITH ORDINALITY AS t (x, y, r, i) WHERE a.area_id = $1",
             6, p6, err, sizeof err) != 0 ||
        s_sql (conn,
             "UPDATE resil.survey_points s SET feeder = n.feeder, nearest_cust = n.cust_id, "
             "distance_m = ST_Distance (n.geom, s.geom) FROM resil.survey_points s2 "
             "CROSS JOIN LATERAL (SELECT c.feeder, c.cust_id, c.geom FROM resil.customers c "
             "WHERE c.area_id = s2.area_id ORDER BY c.geom <-> s2.geom LIMIT 1) n "
             "WHERE s.area_id = $1 AND s2.area_id = $1 AND s2.point_id = s.point_id",
             1, p1, err, sizeof err) != 0)
        goto fail;
    r = PQexecParams (conn,
                      "SELECT count(*), count(feeder), count(DISTINCT feeder), "
                      "coalesce (round (max (distance_m)::numeric, 1)::text, '-'), "
                      "count(*) FILTER (WHERE NOT EXISTS (SELECT 1 FROM resil.patches p "
                      "WHERE p.area_id = s.area_id AND ST_Intersects (p.geom, s.geom))) "
                      "FROM resil.survey_points s WHERE area_id = $1",
                      1, NULL, p1, NULL, NULL, 0);
    if (PQresultStatus (r) != PGRES_TUPLES_OK) {
        snprintf (err, sizeof err, "%s", PQresultErrorMessage (r));
        goto fail;
    }
    if (s_sql (conn, "COMMIT", 0, NULL, err, sizeof err) != 0)
        goto fail;
    printf ("imported: survey %s\narea: %s\ncoordinates: %s\npoints: %s\njoined: %s\n"
            "feeders: %s\nmax_distance_m: %s\noutside_patches: %s\n",
            csv, area_name, geo ? "lon/lat (EPSG:4326)" : "x/y (area SRID)",
            PQgetvalue (r, 0, 0), PQgetvalue (r, 0, 1), PQgetvalue (r, 0, 2),
            PQgetvalue (r, 0, 3), PQgetvalue (r, 0, 4));
    PQclear (r);
    free (ax), free (ay), free (ar);
    s_points_free (&pts);
    PQfinish (conn);
    return IMP_OK;
fail:
    PQclear (r);
    s_rollback (conn);
    err[strcspn (err, "\n")] = '\0';
    fprintf (stderr, "resil import survey: %s: %s\n", csv, err);
    free (ax), free (ay), free (ar);
    s_points_free (&pts);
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
