/*
 * outages.c - GeoJSON outage-polygon snapshots into PostGIS, per-feeder
 * hourly customer counts by a spatial index join there, and the curated
 * observed events (see outages.h for the file format and the hour rules,
 * curate.h for the curation rules).
 *
 * snapshot.h reads each file, its time and the structure of its features;
 * the geometries go to PostGIS as GeoJSON text, where ST_GeomFromGeoJSON
 * parses them, ST_IsValid checks them and ST_Transform brings them into the
 * area's SRID. Everything runs in one transaction so a bad file leaves
 * nothing.
 */
#include "outages.h"
#include "db_int.h"
#include "errmsg.h"
#include "snapshot.h"
#include "utc.h"

#include <inttypes.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HOUR_S 3600

/* ---- Storing one snapshot -------------------------------------------------- */

/* The geometries of a snapshot as PostGIS reads them: parsed, marked WGS 84. */
#define GEOMS_4326                                                                        \
    "SELECT e.ord::int - 1 AS k, ST_SetSRID (ST_GeomFromGeoJSON (e.value), 4326) AS g "   \
    "FROM json_array_elements ($1::json) WITH ORDINALITY AS e (value, ord)"

/* After the bulk check failed with a parse error: finds the first feature
 * PostGIS cannot read, each attempt under its own savepoint, so the message
 * names it. Leaves err naming the file when no single feature fails. */
static void s_find_unparsable (PGconn *conn, const char *path, const snapshot_t *s, char *err,
                             size_t err_len)
{
    char reason[512];
    size_t n = json_array_size (s->geoms);
    for (size_t k = 0; k < n; k++) {
        char *text = json_dumps (json_array_get (s->geoms, k), JSON_COMPACT);
        if (!text)
            break;
        const char *p[1] = {text};
        PGresult *r;
        r = PQexec (conn, "SAVEPOINT outages_feature");
        PQclear (r);
        int ok = db_exec_params_cmd (conn, "SELECT ST_GeomFromGeoJSON ($1::text)", 1, p, "parse",
                                     reason, sizeof reason) == 0;
        r = PQexec (conn, ok ? "RELEASE SAVEPOINT outages_feature"
                             : "ROLLBACK TO SAVEPOINT outages_feature");
        PQclear (r);
        free (text);
        if (!ok) {
            const char *why = strncmp (reason, "parse: ", 7) == 0 ? reason + 7 : reason;
            err_set (err, err_len, "%s: feature %zu: invalid GeoJSON geometry: %s", path,
                     s->index[k], why);
            return;
        }
    }
}

/* Checks and stores one snapshot; *replaced is 1 when it replaced a stored
 * snapshot of the same time. */
static int s_store_snapshot (PGconn *conn, const char *area_id, const char *srid,
                           const char *box, const char *path, const snapshot_t *s,
                           int *replaced, char *err, size_t err_len)
{
    char *geoms = json_dumps (s->geoms, JSON_COMPACT);
    if (!geoms) {
        err_set (err, err_len, "%s: out of memory", path);
        return -1;
    }
    int rc = -1;
    char reason[1024];
    if (db_exec_cmd (conn, "SAVEPOINT outages_snapshot", "savepoint", err, err_len) != 0)
        goto done;

    /* Validity is judged on the geometry as given, before any transform. */
    /* And it must come near the area: a polygon wholly outside the area's
     * extent (box, WGS 84, with a margin) is most often one whose axes were
     * swapped, [latitude, longitude] where GeoJSON has [longitude,
     * latitude], which would otherwise count no customer without a word. */
    const char *pc[2] = {geoms, box};
    PGresult *r = db_exec_params (
        conn,
        "WITH g AS (" GEOMS_4326 ") "
        "SELECT k, CASE WHEN ST_IsEmpty (g) THEN 'empty geometry: a polygon with no ring or "
        "an empty ring' "
        "  WHEN NOT ST_IsValid (g) THEN ST_IsValidReason (g) "
        "  WHEN ST_XMin (g) < -180 OR ST_XMax (g) > 180 OR ST_YMin (g) < -90 OR ST_YMax (g) > 90 "
        "  THEN 'coordinates outside longitude [-180, 180] / latitude [-90, 90]: "
        "GeoJSON must be WGS 84 (RFC 7946)' "
        "  ELSE 'lies wholly outside the study area''s extent (' || $2::text || '): GeoJSON "
        "positions are [longitude, latitude]; are they swapped?' END "
        "FROM g WHERE ST_IsEmpty (g) OR NOT ST_IsValid (g) OR ST_XMin (g) < -180 "
        "  OR ST_XMax (g) > 180 OR ST_YMin (g) < -90 OR ST_YMax (g) > 90 "
        "  OR ($2::text IS NOT NULL AND NOT ST_Intersects (g, ST_GeomFromText ($2::text, 4326))) "
        "ORDER BY k LIMIT 1",
        2, pc, "check", reason, sizeof reason);
    if (!r) {
        PGresult *rb = PQexec (conn, "ROLLBACK TO SAVEPOINT outages_snapshot");
        PQclear (rb);
        err_set (err, err_len, "%s: invalid GeoJSON geometry: %s", path,
                 strncmp (reason, "check: ", 7) == 0 ? reason + 7 : reason);
        s_find_unparsable (conn, path, s, err, err_len);
        goto done;
    }
    if (PQntuples (r) > 0) {
        size_t k = (size_t) strtoul (PQgetvalue (r, 0, 0), NULL, 10);
        err_set (err, err_len, "%s: feature %zu: invalid geometry: %s", path,
                 k < json_array_size (s->geoms) ? s->index[k] : k, PQgetvalue (r, 0, 1));
        PQclear (r);
        goto done;
    }
    PQclear (r);

    char ts[24], hour[24], nf[24];
    snprintf (ts, sizeof ts, "%" PRId64, s->ts);
    snprintf (hour, sizeof hour, "%" PRId64, utc_floor_hour (s->ts));
    snprintf (nf, sizeof nf, "%zu", json_array_size (s->geoms));
    const char *pd[2] = {area_id, ts};
    r = db_exec_params (conn,
                        "DELETE FROM resil.outage_snapshots "
                        "WHERE area_id = $1::int AND ts = to_timestamp ($2::double precision)",
                        2, pd, "replacing", reason, sizeof reason);
    if (!r) {
        err_set (err, err_len, "%s: %s", path, reason);
        goto done;
    }
    *replaced = atoi (PQcmdTuples (r)) > 0;
    PQclear (r);

    /* The union of the snapshot's polygons is the outage footprint of its
     * time; a customer inside it is out whichever polygon covers it. */
    const char *pi[7] = {area_id, ts, hour, path, nf, srid, geoms};
    if (db_exec_params_cmd (
            conn,
            "INSERT INTO resil.outage_snapshots (area_id, ts, hour, source, n_features, geom) "
            "SELECT $1::int, to_timestamp ($2::double precision), "
            "  to_timestamp ($3::double precision), $4, $5::int, "
            "  (SELECT ST_Multi (ST_CollectionExtract (ST_Union (ST_Transform ("
            "      ST_SetSRID (ST_GeomFromGeoJSON (e.value), 4326), $6::int)), 3)) "
            "   FROM json_array_elements ($7::json) AS e (value))",
            7, pi, "storing", reason, sizeof reason) != 0) {
        err_set (err, err_len, "%s: %s", path, reason);
        goto done;
    }
    rc = db_exec_cmd (conn, "RELEASE SAVEPOINT outages_snapshot", "savepoint", err, err_len);
done:
    free (geoms);
    return rc;
}

/* ---- Hourly counts and curation -------------------------------------------- */

typedef struct {
    uint32_t n_feeders;
    int32_t *feeder_id;  /* ascending */
    uint32_t *customers; /* per feeder */
} feeders_t;

static void s_feeders_clear (feeders_t *f)
{
    free (f->feeder_id);
    free (f->customers);
    memset (f, 0, sizeof *f);
}

static int s_feeder_col (const feeders_t *f, int32_t id)
{
    uint32_t lo = 0, hi = f->n_feeders;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (f->feeder_id[mid] < id)
            lo = mid + 1;
        else if (f->feeder_id[mid] > id)
            hi = mid;
        else
            return (int) mid;
    }
    return -1;
}

static int s_load_feeders (PGconn *conn, const char *area_id, const char *area_name,
                         feeders_t *f, char *err, size_t err_len)
{
    memset (f, 0, sizeof *f);
    const char *p[1] = {area_id};
    PGresult *r = db_exec_params (conn,
                                  "SELECT feeder, sum (customers)::bigint FROM resil.customers "
                                  "WHERE area_id = $1::int AND feeder IS NOT NULL "
                                  "GROUP BY feeder ORDER BY feeder",
                                  1, p, "reading the area's feeders", err, err_len);
    if (!r)
        return -1;
    int n = PQntuples (r);
    if (n == 0) {
        err_set (err, err_len, "area %s has no customers on a feeder to count", area_name);
        PQclear (r);
        return -1;
    }
    f->feeder_id = malloc ((size_t) n * sizeof *f->feeder_id);
    f->customers = malloc ((size_t) n * sizeof *f->customers);
    if (!f->feeder_id || !f->customers) {
        err_set (err, err_len, "reading the area's feeders: out of memory");
        PQclear (r);
        s_feeders_clear (f);
        return -1;
    }
    for (int i = 0; i < n; i++) {
        long long c = strtoll (PQgetvalue (r, i, 1), NULL, 10);
        if (c < 0 || c > (long long) UINT32_MAX) {
            err_set (err, err_len, "area %s: feeder %s has %lld customers, beyond range",
                     area_name, PQgetvalue (r, i, 0), c);
            PQclear (r);
            s_feeders_clear (f);
            return -1;
        }
        f->feeder_id[i] = (int32_t) strtol (PQgetvalue (r, i, 0), NULL, 10);
        f->customers[i] = (uint32_t) c;
    }
    f->n_feeders = (uint32_t) n;
    PQclear (r);
    return 0;
}

/* The area's hourly record: hour 0 is first_hour; for each hour of the span
 * the snapshot standing for it (0 when missing) and its state.
 *
 * Only some hours carry per-feeder counts ("rows"): every snapshot and held
 * hour, and of each run of missing hours the first max_gap + 1. Storms
 * imported months apart would otherwise make a dense hours x feeders matrix
 * of thousands of all-zero hours (five city storms: 14,606 hours x 630
 * feeders). Curation over the rows alone gives exactly the result over the
 * whole span: a missing hour is never a candidate nor an artifact, the
 * max_gap + 1 zero rows kept of a long run still keep the candidates on its
 * two sides more than max_gap non-candidate hours apart, so no event spans
 * a dropped hour, and within an event rows and hours coincide. */
typedef struct {
    int64_t first_hour;
    uint32_t n_hours, n_feeders;
    uint32_t n_rows;
    uint32_t *out;          /* n_rows * n_feeders */
    uint32_t *row_hour;     /* n_rows: the span hour of each row, ascending */
    int32_t *hour_row;      /* per hour: its row, -1 for a dropped missing hour */
    int64_t *snapshot_id;   /* per hour, 0 when missing */
    uint8_t *state;         /* 0 snapshot, 1 held, 2 missing */
} record_t;

static const char *const s_STATE_NAME[3] = {"snapshot", "held", "missing"};

static void s_record_clear (record_t *rec)
{
    free (rec->out);
    free (rec->row_hour);
    free (rec->hour_row);
    free (rec->snapshot_id);
    free (rec->state);
    memset (rec, 0, sizeof *rec);
}

/* The span of the area's record from its stored snapshots: one per hour
 * (the latest) marks its hour as a snapshot hour; every other hour starts
 * as missing. Leaves rec empty (n_hours 0) when there is no snapshot. */
static int s_record_span (PGconn *conn, const char *area_id, record_t *rec,
                          outages_report_t *rep, char *err, size_t err_len)
{
    const char *p[1] = {area_id};
    PGresult *r = db_exec_params (
        conn,
        "SELECT DISTINCT ON (hour) snapshot_id, extract (epoch FROM hour)::bigint, "
        "  count (*) OVER (PARTITION BY hour) "
        "FROM resil.outage_snapshots WHERE area_id = $1::int ORDER BY hour, ts DESC",
        1, p, "reading the stored snapshots", err, err_len);
    if (!r)
        return -1;
    int n_used = PQntuples (r);
    for (int i = 0; i < n_used; i++)
        rep->n_snapshots += (size_t) strtoull (PQgetvalue (r, i, 2), NULL, 10);
    rep->n_superseded = rep->n_snapshots - (size_t) n_used;
    if (n_used == 0) {
        PQclear (r);
        return 0;
    }
    int64_t first = strtoll (PQgetvalue (r, 0, 1), NULL, 10);
    int64_t last = strtoll (PQgetvalue (r, n_used - 1, 1), NULL, 10);
    int64_t span = (last - first) / HOUR_S + 1;
    if (span > 10 * 366 * 24) {
        PQclear (r);
        return err_fail (err, err_len, "the area's snapshots span %" PRId64 " hours, more than "
                         "ten years: check the snapshot times", span);
    }
    rec->first_hour = first;
    rec->n_hours = (uint32_t) span;
    rec->snapshot_id = calloc (rec->n_hours, sizeof *rec->snapshot_id);
    rec->state = malloc (rec->n_hours);
    rec->hour_row = malloc (rec->n_hours * sizeof *rec->hour_row);
    rec->row_hour = malloc (rec->n_hours * sizeof *rec->row_hour);
    if (!rec->snapshot_id || !rec->state || !rec->hour_row || !rec->row_hour) {
        PQclear (r);
        return err_fail (err, err_len, "out of memory for %u hours", rec->n_hours);
    }
    memset (rec->state, 2, rec->n_hours);
    for (int i = 0; i < n_used; i++) {
        int64_t h = (strtoll (PQgetvalue (r, i, 1), NULL, 10) - rec->first_hour) / HOUR_S;
        rec->snapshot_id[h] = strtoll (PQgetvalue (r, i, 0), NULL, 10);
        rec->state[h] = 0;
    }
    PQclear (r);
    return 0;
}

/* Hours without a snapshot repeat the last snapshot hour for at most
 * hold_hours; beyond that they are missing and zero, and only the first
 * max_gap + 1 of a run of them get a row. */
static void s_classify_hours (record_t *rec, uint32_t hold_hours, uint32_t max_gap,
                              outages_report_t *rep)
{
    int64_t last_snap = -1;
    uint64_t run = 0; /* missing hours so far in the current run */
    for (uint32_t h = 0; h < rec->n_hours; h++) {
        int row = 1;
        if (rec->state[h] == 0) {
            last_snap = h;
            run = 0;
        } else if (last_snap >= 0 && (int64_t) h - last_snap <= (int64_t) hold_hours) {
            rec->state[h] = 1;
            rec->snapshot_id[h] = rec->snapshot_id[last_snap];
            rep->n_held_hours++;
        } else {
            rep->n_missing_hours++;
            row = ++run <= (uint64_t) max_gap + 1;
        }
        rec->hour_row[h] = row ? (int32_t) rec->n_rows : -1;
        if (row)
            rec->row_hour[rec->n_rows++] = h;
    }
}

/* The spatial join: for each hour's snapshot, the customers its union
 * intersects (points on the boundary count as inside), found through the
 * GiST index on resil.customers.geom, summed per feeder into the hour's
 * row of rec->out. The union is cut into small parts first so that a
 * footprint of scattered polygons does not hand the index one bounding box
 * over half the city; DISTINCT counts a premise on the seam of two parts
 * once.
 *
 * The area and feeder conditions are applied only after the spatial match
 * (the MATERIALIZED fence keeps the planner from pushing them into the
 * join). An import usually runs right after its area was stored, before
 * autovacuum has analysed resil.customers; with no or stale statistics the
 * planner then judged "area_id = $1 AND feeder IS NOT NULL" selective and
 * ANDed the btree on (area_id, feeder) - the whole area, 200,000 entries -
 * into the probe of every polygon part, which took 30-70 s on the city
 * instead of about 1 s. The GiST probe alone has no such trap, whatever the
 * statistics. */
static int s_count_customers (PGconn *conn, const char *area_id, const feeders_t *fd,
                              record_t *rec, char *err, size_t err_len)
{
    const char *p[1] = {area_id};
    PGresult *r = db_exec_params (
        conn,
        "WITH used AS ("
        "  SELECT DISTINCT ON (hour) hour, geom FROM resil.outage_snapshots "
        "  WHERE area_id = $1::int ORDER BY hour, ts DESC), "
        "parts AS (SELECT hour, ST_Subdivide (geom, 255) AS g FROM used WHERE geom IS NOT NULL), "
        "near AS MATERIALIZED (SELECT p.hour, c.area_id, c.cust_id, c.feeder, c.customers "
        "  FROM parts p JOIN resil.customers c ON ST_Intersects (p.g, c.geom)), "
        "hit AS (SELECT DISTINCT hour, cust_id, feeder, customers FROM near "
        "  WHERE area_id = $1::int AND feeder IS NOT NULL) "
        "SELECT extract (epoch FROM hour)::bigint, feeder, sum (customers)::bigint "
        "FROM hit GROUP BY hour, feeder",
        1, p, "counting customers inside the outage polygons", err, err_len);
    if (!r)
        return -1;
    for (int i = 0; i < PQntuples (r); i++) {
        int64_t h = (strtoll (PQgetvalue (r, i, 0), NULL, 10) - rec->first_hour) / HOUR_S;
        int col = s_feeder_col (fd, (int32_t) strtol (PQgetvalue (r, i, 1), NULL, 10));
        if (h < 0 || h >= rec->n_hours || col < 0) {
            err_set (err, err_len, "counting customers: hour or feeder %s out of range",
                     PQgetvalue (r, i, 1));
            PQclear (r);
            return -1;
        }
        rec->out[(size_t) rec->hour_row[h] * fd->n_feeders + (size_t) col] =
            (uint32_t) strtoull (PQgetvalue (r, i, 2), NULL, 10);
    }
    PQclear (r);
    return 0;
}

/* A held hour shows the counts of the snapshot hour it repeats. */
static void s_copy_held_hours (record_t *rec)
{
    for (uint32_t h = 0, src = 0; h < rec->n_hours; h++) {
        if (rec->state[h] == 0)
            src = h;
        else if (rec->state[h] == 1)
            memcpy (rec->out + (size_t) rec->hour_row[h] * rec->n_feeders,
                    rec->out + (size_t) rec->hour_row[src] * rec->n_feeders,
                    rec->n_feeders * sizeof *rec->out);
    }
}

/* Builds the record from the stored snapshots: one per hour (the latest),
 * held and missing hours classified, customers counted per feeder in
 * PostGIS for the snapshot hours and copied into the hours they hold. On
 * -1 rec is left empty. */
static int s_build_record (PGconn *conn, const char *area_id, const feeders_t *fd,
                           uint32_t hold_hours, uint32_t max_gap, record_t *rec,
                           outages_report_t *rep, char *err, size_t err_len)
{
    memset (rec, 0, sizeof *rec);
    rec->n_feeders = fd->n_feeders;
    if (s_record_span (conn, area_id, rec, rep, err, err_len) != 0) {
        s_record_clear (rec);
        return -1;
    }
    if (rec->n_hours == 0)
        return 0;
    s_classify_hours (rec, hold_hours, max_gap, rep);
    rec->out = calloc ((size_t) rec->n_rows * fd->n_feeders, sizeof *rec->out);
    if (!rec->out) {
        err_set (err, err_len, "out of memory for %u hours x %u feeders", rec->n_rows,
                 fd->n_feeders);
        s_record_clear (rec);
        return -1;
    }
    if (s_count_customers (conn, area_id, fd, rec, err, err_len) != 0) {
        s_record_clear (rec);
        return -1;
    }
    s_copy_held_hours (rec);
    return 0;
}

/* Writes every hour of the span to resil.outage_hours (a dropped missing
 * hour as the zero row it stands for; curation results are per row) and
 * the non-zero per-feeder counts of the rows to resil.outage_counts. */
static int s_store_hours (PGconn *conn, const char *area_id, const record_t *rec,
                        const feeders_t *fd, const curate_result_t *cr,
                        outages_report_t *rep, char *err, size_t err_len)
{
    db_copy_t c;
    if (db_copy_begin (&c, conn,
                       "COPY resil.outage_hours (area_id, hour, snapshot_id, state, customers_out, "
                       "out_share, feeders_over, artifact, candidate) FROM STDIN",
                       "storing resil.outage_hours", err, err_len) != 0)
        return -1;
    int rc = 0;
    char ts[32];
    for (uint32_t h = 0; rc == 0 && h < rec->n_hours; h++) {
        utc_format (rec->first_hour + (int64_t) h * HOUR_S, UTC_SQL, ts, sizeof ts);
        char sid[24] = "\\N";
        if (rec->snapshot_id[h])
            snprintf (sid, sizeof sid, "%" PRId64, rec->snapshot_id[h]);
        int32_t k = rec->hour_row[h];
        uint64_t total = k >= 0 ? cr->total_out[k] : 0;
        sbuf_printf (&c.buf, "%s\t%s\t%s\t%s\t%" PRIu64 "\t%.17g\t%u\t%s\t%s\n", area_id, ts, sid,
                     s_STATE_NAME[rec->state[h]], total,
                     (double) total / (double) cr->total_customers,
                     k >= 0 ? cr->feeders_over[k] : 0, k >= 0 && cr->artifact[k] ? "t" : "f",
                     k >= 0 && cr->candidate[k] ? "t" : "f");
        rc = db_copy_row_done (&c, err, err_len);
    }
    if (db_copy_close (&c, rc, err, err_len) != 0)
        return -1;

    if (db_copy_begin (&c, conn,
                       "COPY resil.outage_counts (area_id, hour, feeder, customers_out) FROM STDIN",
                       "storing resil.outage_counts", err, err_len) != 0)
        return -1;
    for (uint32_t k = 0; rc == 0 && k < rec->n_rows; k++) {
        const uint32_t *row = rec->out + (size_t) k * rec->n_feeders;
        int have_ts = 0;
        for (uint32_t f = 0; rc == 0 && f < rec->n_feeders; f++) {
            if (row[f] == 0)
                continue;
            if (!have_ts) {
                utc_format (rec->first_hour + (int64_t) rec->row_hour[k] * HOUR_S, UTC_SQL, ts,
                            sizeof ts);
                have_ts = 1;
            }
            sbuf_printf (&c.buf, "%s\t%s\t%d\t%u\n", area_id, ts, fd->feeder_id[f], row[f]);
            rep->n_count_rows++;
            rc = db_copy_row_done (&c, err, err_len);
        }
    }
    return db_copy_close (&c, rc, err, err_len);
}

static int s_store_events (PGconn *conn, const char *area_id, const char *area_name,
                         const record_t *rec, const curate_result_t *cr,
                         const curate_params_t *cp, char *err, size_t err_len)
{
    json_t *pj = json_pack ("{s:f, s:f, s:I, s:I, s:I}", "artifact_share", cp->artifact_share,
                            "feeder_share", cp->feeder_share, "min_feeders",
                            (json_int_t) cp->min_feeders, "max_gap", (json_int_t) cp->max_gap,
                            "min_span", (json_int_t) cp->min_span);
    char *params = pj ? json_dumps (pj, JSON_COMPACT | JSON_SORT_KEYS) : NULL;
    json_decref (pj);
    if (!params) {
        err_set (err, err_len, "storing curated events: out of memory");
        return -1;
    }
    int rc = 0;
    for (uint32_t i = 0; rc == 0 && i < cr->n_events; i++) {
        const curate_event_t *e = &cr->events[i];
        /* Curation counted rows; an event's rows are consecutive hours. */
        int64_t t0 = rec->first_hour + (int64_t) rec->row_hour[e->first_hour] * HOUR_S;
        char name[160], start[32], peak_t[32], no[16], nh[16], pk[32], du[32], au[32], nc[16];
        char stamp[16];
        utc_format (t0, UTC_COMPACT_HOUR, stamp, sizeof stamp);
        snprintf (name, sizeof name, "%s-obs-%s", area_name, stamp);
        utc_format (t0, UTC_SQL, start, sizeof start);
        utc_format (t0 + (int64_t) e->peak_hour * HOUR_S, UTC_SQL, peak_t, sizeof peak_t);
        snprintf (no, sizeof no, "%u", i);
        snprintf (nh, sizeof nh, "%u", e->n_hours);
        snprintf (pk, sizeof pk, "%.17g", e->peak);
        snprintf (du, sizeof du, "%.17g", e->duration);
        snprintf (au, sizeof au, "%.17g", e->auc);
        snprintf (nc, sizeof nc, "%u", e->n_candidate);
        sbuf_t obs = {0}, art = {0};
        sbuf_uint_array (&obs, e->observed, e->n_hours);
        sbuf_printf (&art, "{");
        int first_art = 1;
        for (uint32_t k = 0; k < e->n_hours; k++) {
            if (cr->artifact[e->first_hour + k]) {
                sbuf_printf (&art, "%s%u", first_art ? "" : ",", k);
                first_art = 0;
            }
        }
        sbuf_printf (&art, "}");
        if (obs.failed || art.failed) {
            err_set (err, err_len, "storing curated events: out of memory");
            rc = -1;
        } else {
            const char *p[13] = {area_id, no, name, start, nh, obs.data, pk,
                                 du,      au, peak_t, nc, art.data, params};
            rc = db_exec_params_cmd (
                conn,
                "INSERT INTO resil.curated_events (area_id, event_no, name, start_time, n_hours, "
                "observed, obs_peak, obs_duration, obs_auc, peak_time, n_candidate_hours, "
                "artifact_hours, params) VALUES ($1::int, $2::int, $3, $4::timestamptz, $5::int, "
                "$6::int[], $7::float8, $8::float8, $9::float8, $10::timestamptz, $11::int, "
                "$12::int[], $13::jsonb)",
                13, p, "storing resil.curated_events", err, err_len);
        }
        sbuf_free (&obs);
        sbuf_free (&art);
    }
    free (params);
    return rc;
}

/* ---- The import ------------------------------------------------------------- */

void outages_options_defaults (outages_options_t *o)
{
    curate_params_defaults (&o->curate);
    o->hold_hours = 3;
}

/* Finds the area (its id and SRID as text), takes its outage lock and
 * clears the rows the import recomputes. */
static int s_open_area (PGconn *conn, const char *area_name, char *area_id, char *srid,
                        size_t id_len, char *err, size_t err_len)
{
    const char *pa[1] = {area_name};
    PGresult *r = db_exec_params (conn, "SELECT area_id, srid FROM resil.areas WHERE name = $1", 1,
                                  pa, "looking up the area", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        return err_fail (err, err_len, "area %s is not stored: store the study area first",
                         area_name);
    }
    snprintf (area_id, id_len, "%s", PQgetvalue (r, 0, 0));
    snprintf (srid, id_len, "%s", PQgetvalue (r, 0, 1));
    PQclear (r);

    /* Two imports for one area would interleave their recomputations. */
    const char *pl[1] = {area_id};
    if (db_exec_params_cmd (conn,
                            "SELECT pg_advisory_xact_lock (hashtext ('resil.outages'), $1::int)",
                            1, pl, "locking the area's outages", err, err_len) != 0)
        return -1;
    static const char *const clear[3] = {
        "DELETE FROM resil.curated_events WHERE area_id = $1::int",
        "DELETE FROM resil.outage_counts WHERE area_id = $1::int",
        "DELETE FROM resil.outage_hours WHERE area_id = $1::int"};
    for (int i = 0; i < 3; i++)
        if (db_exec_params_cmd (conn, clear[i], 1, pl, "clearing the area's curated outages", err,
                                err_len) != 0)
            return -1;
    return 0;
}

/* Reads and stores each snapshot file in turn; two files with one time in
 * the same import are refused. */
/* The area's extent in WGS 84 with half a degree around it, as WKT into
 * box; "" when the area has no nodes. 0 / -1. */
static int s_area_box (PGconn *conn, const char *area_id, const char *srid, char *box,
                       size_t len, char *err, size_t err_len)
{
    const char *p[2] = {area_id, srid};
    PGresult *r = db_exec_params (
        conn,
        "SELECT ST_AsText (ST_Expand (ST_Envelope (ST_Transform (ST_SetSRID ("
        "  ST_Extent (geom)::geometry, $2::int), 4326)), 0.5)) "
        "FROM resil.nodes WHERE area_id = $1::int",
        2, p, "the area's extent", err, err_len);
    if (!r)
        return -1;
    snprintf (box, len, "%s", PQntuples (r) && !PQgetisnull (r, 0, 0) ? PQgetvalue (r, 0, 0) : "");
    PQclear (r);
    return 0;
}

static int s_store_files (PGconn *conn, const char *area_id, const char *srid,
                          const char *const *paths, size_t n, outages_report_t *rep, char *err,
                          size_t err_len)
{
    char box[512];
    if (s_area_box (conn, area_id, srid, box, sizeof box, err, err_len) != 0)
        return -1;
    int64_t *times = malloc ((n ? n : 1) * sizeof *times);
    if (!times)
        return err_fail (err, err_len, "out of memory for %zu snapshot files", n);
    int rc = 0;
    for (size_t i = 0; rc == 0 && i < n; i++) {
        snapshot_t *s = snapshot_read (paths[i], err, err_len);
        if (!s) {
            rc = -1;
            break;
        }
        for (size_t j = 0; j < i; j++)
            if (times[j] == s->ts) {
                char t[32];
                utc_format (s->ts, UTC_SQL, t, sizeof t);
                err_set (err, err_len, "%s: snapshot time %s is also the time of %s", paths[i],
                         t, paths[j]);
                rc = -1;
                break;
            }
        times[i] = s->ts;
        int replaced = 0;
        if (rc == 0)
            rc = s_store_snapshot (conn, area_id, srid, *box ? box : NULL, paths[i], s, &replaced,
                                   err, err_len);
        if (rc == 0) {
            rep->n_files++;
            rep->n_features += json_array_size (s->geoms);
            rep->n_null_features += s->n_null;
            rep->n_replaced += (size_t) replaced;
        }
        snapshot_destroy (&s);
    }
    free (times);
    return rc;
}

/* Recomputes the area's hourly record, its curation and their rows from
 * all its stored snapshots, and fills the report's totals. */
static int s_recompute (PGconn *conn, const char *area_id, const char *area_name,
                        const outages_options_t *opt, outages_report_t *rep, char *err,
                        size_t err_len)
{
    feeders_t fd;
    if (s_load_feeders (conn, area_id, area_name, &fd, err, err_len) != 0)
        return -1;
    record_t rec;
    curate_result_t *cr = NULL;
    int rc = s_build_record (conn, area_id, &fd, opt->hold_hours, opt->curate.max_gap, &rec, rep,
                             err, err_len);
    if (rc == 0)
        rc = curate_run (rec.out, rec.n_rows, fd.n_feeders, fd.customers, &opt->curate, &cr, err,
                         err_len);
    if (rc == 0)
        rc = s_store_hours (conn, area_id, &rec, &fd, cr, rep, err, err_len);
    if (rc == 0)
        rc = s_store_events (conn, area_id, area_name, &rec, cr, &opt->curate, err, err_len);
    if (rc == 0) {
        rep->n_hours = rec.n_hours;
        rep->first_hour = rec.n_hours ? rec.first_hour : 0;
        rep->n_artifact_hours = cr->n_artifact_hours;
        rep->n_candidate_hours = cr->n_candidate_hours;
        rep->n_events = cr->n_events;
        rep->n_dropped = cr->n_dropped;
        for (uint32_t h = 0; h < cr->n_hours; h++)
            if (cr->total_out[h] > rep->max_customers_out)
                rep->max_customers_out = cr->total_out[h];
    }
    curate_result_destroy (&cr);
    s_record_clear (&rec);
    s_feeders_clear (&fd);
    return rc;
}

/* Everything after BEGIN; the caller commits on 0 and rolls back on -1. */
static int s_import_in_tx (PGconn *conn, const char *area_name, const char *const *paths,
                           size_t n, const outages_options_t *opt, outages_report_t *rep,
                           char *err, size_t err_len)
{
    char area_id[24], srid[24];
    if (s_open_area (conn, area_name, area_id, srid, sizeof area_id, err, err_len) != 0)
        return -1;
    if (s_store_files (conn, area_id, srid, paths, n, rep, err, err_len) != 0)
        return -1;
    return s_recompute (conn, area_id, area_name, opt, rep, err, err_len);
}

int outages_import_geojson (PGconn *conn, const char *area_name, const char *const *paths,
                            size_t n, const outages_options_t *opt, outages_report_t *report,
                            char *err, size_t err_len)
{
    if (!conn || PQstatus (conn) != CONNECTION_OK) {
        err_set (err, err_len, "outage import: no database connection");
        return -1;
    }
    if (!area_name || !*area_name) {
        err_set (err, err_len, "outage import: no area name");
        return -1;
    }
    if (n > 0 && !paths) {
        err_set (err, err_len, "outage import: no file list");
        return -1;
    }
    for (size_t i = 0; i < n; i++)
        if (!paths[i] || !*paths[i]) {
            err_set (err, err_len, "outage import: file %zu has no path", i);
            return -1;
        }
    outages_options_t defaults;
    outages_options_defaults (&defaults);
    if (!opt)
        opt = &defaults;
    if (curate_params_check (&opt->curate, err, err_len) != 0)
        return -1;
    if (PQtransactionStatus (conn) != PQTRANS_IDLE) {
        err_set (err, err_len, "outage import: the connection is inside a transaction; the "
                               "import must be its own transaction");
        return -1;
    }
    outages_report_t rep;
    memset (&rep, 0, sizeof rep);
    int rc = db_exec_cmd (conn, "BEGIN", "outage import: BEGIN", err, err_len);
    /* ST_IsValid reports why a geometry is invalid as a NOTICE; the reason
     * is read with ST_IsValidReason instead, so notices are silenced for
     * this transaction only. */
    if (rc == 0)
        rc = db_exec_cmd (conn, "SET LOCAL client_min_messages TO warning",
                          "outage import: configuring the transaction", err, err_len);
    /* The counting query's row estimates are far above what it reads, so
     * the server would JIT-compile it: about 0.3 s of compilation for a
     * one-shot query of about 1 s on the city. */
    if (rc == 0)
        rc = db_exec_cmd (conn, "SET LOCAL jit TO off",
                          "outage import: configuring the transaction", err, err_len);
    if (rc == 0) {
        rc = s_import_in_tx (conn, area_name, paths, n, opt, &rep, err, err_len);
        if (rc == 0)
            rc = db_exec_cmd (conn, "COMMIT", "outage import: COMMIT", err, err_len);
        if (rc != 0)
            db_rollback (conn);
    }
    if (rc == 0 && report)
        *report = rep;
    return rc;
}

void outages_report_print (const outages_report_t *r, FILE *out)
{
    char first[32] = "-";
    if (r->n_hours)
        utc_format (r->first_hour, UTC_SQL, first, sizeof first);
    fprintf (out,
             "files: %zu\nfeatures: %zu\nnull_features: %zu\nreplaced: %zu\n"
             "snapshots: %zu\nsuperseded: %zu\nfirst_hour: %s\nhours: %u\n"
             "held_hours: %u\nmissing_hours: %u\ncount_rows: %zu\nmax_customers_out: %" PRIu64
             "\nartifact_hours: %u\ncandidate_hours: %u\nevents: %u\ndropped_runs: %u\n",
             r->n_files, r->n_features, r->n_null_features, r->n_replaced, r->n_snapshots,
             r->n_superseded, first, r->n_hours, r->n_held_hours, r->n_missing_hours,
             r->n_count_rows, r->max_customers_out, r->n_artifact_hours, r->n_candidate_hours,
             r->n_events, r->n_dropped);
}
