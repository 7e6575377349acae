/*
 * outages.h - observed outages from outage-polygon snapshots (MODEL.md
 * section 9): GeoJSON snapshot files go into PostGIS, customers inside each
 * hour's polygons are counted per feeder there with a spatial index join,
 * and curate.h turns the hourly counts into curated observed events stored
 * with their trajectories and metrics (schemas/004_outages.sql).
 *
 * Snapshot files (docs/curation.md has examples):
 *   - an RFC 7946 FeatureCollection of Polygon / MultiPolygon features in
 *     WGS 84 longitude/latitude (EPSG:4326); a feature with a null geometry
 *     carries no location and is skipped (counted in the report); any other
 *     geometry type, a geometry PostGIS cannot parse or one that is not
 *     valid (ST_IsValid) refuses the import, naming the file and the
 *     0-based feature index. A "crs" member other than WGS 84 is refused,
 *     since the coordinates would silently be read as lon/lat.
 *   - its time: a top-level "timestamp" member, an RFC 3339 string
 *     ("2023-08-24T21:15:00Z", seconds and fraction optional, "Z" or an
 *     offset "+hh:mm" required: utc.h's grammar) or a number of Unix
 *     seconds; else the file name holds YYYYMMDDTHHMMZ (e.g.
 *     "outages_20230824T2115Z.geojson"), in UTC. Neither: the import is
 *     refused. snapshot.h reads the files (snapshot_parse_time, the time
 *     rule alone).
 *   - a FeatureCollection without features records "nothing out".
 *
 * Hours: a snapshot's time is floored to the UTC hour; in an hour with
 * several snapshots the latest one stands for the hour. An hour without a
 * snapshot is "held": it repeats the most recent earlier hour that had one
 * (a snapshot shows the state until the next one), for at most hold_hours
 * hours; later hours without a snapshot are "missing" and read as nothing
 * out, so that a gap in the record never becomes a long invented outage.
 * With hold_hours <= max_gap a missing hour can never fall inside an event.
 *
 * Customers are counted with the customer counts of resil.customers (the
 * graph-derived proxy; utility attributes in the features are ignored), per
 * feeder of resil.customers.feeder; premises on no feeder are left out of
 * the counts and of the systemwide total.
 */
#ifndef RESIL_OUTAGES_H
#define RESIL_OUTAGES_H

#include "curate.h"

#include <libpq-fe.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef struct {
    curate_params_t curate;
    uint32_t hold_hours; /* hours a snapshot stands for beyond its own; default 3 */
} outages_options_t;

/* Fills o with the defaults (curate_params_defaults, hold_hours 3). */
void outages_options_defaults (outages_options_t *o);

/* What an import did, for printing. Counts of the files are of this import;
 * counts from n_snapshots on are of the area's whole stored record, from
 * which hours, counts and events are recomputed. */
typedef struct {
    size_t n_files;           /* snapshot files read */
    size_t n_features;        /* polygon features stored */
    size_t n_null_features;   /* features with a null geometry, skipped */
    size_t n_replaced;        /* stored snapshots replaced (same area and time) */
    size_t n_snapshots;       /* snapshots stored for the area */
    size_t n_superseded;      /* of those, not used: a later one in the same hour */
    uint32_t n_hours;         /* hours from the first to the last snapshot hour */
    uint32_t n_held_hours;    /* hours repeating an earlier snapshot */
    uint32_t n_missing_hours; /* hours beyond hold_hours, read as nothing out */
    size_t n_count_rows;      /* resil.outage_counts rows */
    uint64_t max_customers_out; /* largest hourly systemwide count */
    uint32_t n_artifact_hours, n_candidate_hours;
    uint32_t n_events;        /* curated events stored */
    uint32_t n_dropped;       /* runs shorter than min_span */
    int64_t first_hour;       /* Unix seconds of hour 0; 0 when n_hours == 0 */
} outages_report_t;

/* Imports the snapshot files paths[0..n-1] for the stored area area_name,
 * then recomputes the area's resil.outage_hours, outage_counts and
 * curated_events from all its stored snapshots with opt (NULL: defaults).
 * A snapshot already stored with the same time is replaced; two files with
 * the same time in one import are refused. n == 0 only recomputes, e.g.
 * with other curation parameters. Curated events are named
 * "<area>-obs-YYYYMMDDTHHZ" after their first hour.
 *
 * One transaction on conn, which must not be inside one already: on any
 * error the import is rolled back whole, the database is exactly as before,
 * and err names the file (and feature index) and the reason. report (may be
 * NULL) is filled on success. The connection is borrowed. 0 / -1. */
int outages_import_geojson (PGconn *conn, const char *area_name, const char *const *paths,
                            size_t n, const outages_options_t *opt, outages_report_t *report,
                            char *err, size_t err_len);

/* Writes the report as "key: value" lines, the counts an importer prints. */
void outages_report_print (const outages_report_t *r, FILE *out);

#endif
