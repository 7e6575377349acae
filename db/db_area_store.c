/*
 * db_area_store.c - storing a study area in PostGIS (db_store_area in db.h,
 * and db_area_check / db_area_put for db_store_study): the resil.areas row,
 * then nodes, components, customers, patches, depots and feeders, and the
 * sewer layer when the area has one, all as geometries in the area's SRID.
 *
 * Rows go through COPY in binary format (db_int.h), flushed every megabyte
 * so a city area never sits in memory twice; the three large tables get a
 * partition of their own per area whose indexes are built after its rows
 * are in (s_store_partition). Storing the city this way takes about a
 * quarter of the time of a text COPY into the indexed tables
 * (docs/benchmarks.md). An area is keyed by its name and stored once:
 * storing it again finds it and leaves it as it is.
 */
#include "db.h"
#include "db_int.h"
#include "errmsg.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int db_area_check (const area_t *a, char *err, size_t err_len)
{
    if (!a->name[0]) {
        err_set (err, err_len, "area: name is empty");
        return -1;
    }
    if (a->srid <= 0) {
        err_set (err, err_len, "area %s: srid must be positive, got %d", a->name, (int) a->srid);
        return -1;
    }
    for (uint32_t e = 0; e < a->n_edges; e++) {
        if (a->edge_from[e] >= a->n_nodes || a->edge_to[e] >= a->n_nodes) {
            err_set (err, err_len, "area %s: components[%u] refers to a node out of range",
                     a->name, e);
            return -1;
        }
        if (!comp_kind_name (a->edge_kind[e])) {
            err_set (err, err_len, "area %s: components[%u].kind %u is not a kind", a->name, e,
                     (unsigned) a->edge_kind[e]);
            return -1;
        }
        if (a->edge_feeder[e] >= a->n_feeders || a->edge_patch[e] >= a->n_patches) {
            err_set (err, err_len, "area %s: components[%u] refers to a feeder or patch out of "
                     "range", a->name, e);
            return -1;
        }
    }
    for (uint32_t f = 0; f < a->n_feeders; f++)
        if (a->feeder_root[f] >= a->n_nodes) {
            err_set (err, err_len, "area %s: feeders[%u].root out of range", a->name, f);
            return -1;
        }
    for (uint32_t c = 0; c < a->n_customers; c++)
        if (a->cust_node[c] >= a->n_nodes || a->cust_count[c] > INT32_MAX) {
            err_set (err, err_len, "area %s: customers[%u] has a bad node or count", a->name, c);
            return -1;
        }
    return 0;
}

/* A node's feeder as a COPY field: NULL for a node no feeder reaches
 * (UINT32_MAX in the feeder map). */
static void s_put_feeder (sbuf_t *b, uint32_t feeder)
{
    if (feeder == UINT32_MAX)
        db_bin_null (b);
    else
        db_bin_int4 (b, (int32_t) feeder);
}

/* What the row writers of one area share: the area and its id, and what is
 * derived from it for the rows. */
typedef struct {
    const area_t *a;
    int32_t area_id;
    int32_t srid;
    uint32_t *node_feeder; /* per node, its feeder; UINT32_MAX when none reaches it */
    uint32_t *f_edges;     /* per feeder: components */
    uint32_t *f_points;    /* per feeder: customer points */
    uint64_t *f_cust;      /* per feeder: customers */
    uint8_t *sewer_kind;   /* per sewer node: 0 junction, 1 wet well, 2 outfall */
} rows_t;

static void s_rows_free (rows_t *r)
{
    free (r->node_feeder);
    free (r->f_edges);
    free (r->f_points);
    free (r->f_cust);
    free (r->sewer_kind);
}

/* Each node's feeder: a feeder's root, and the downstream node of each of
 * its components. 0 / -1. */
static int s_node_feeders (rows_t *r, char *err, size_t err_len)
{
    const area_t *a = r->a;
    r->node_feeder = malloc ((size_t) (a->n_nodes ? a->n_nodes : 1) * sizeof *r->node_feeder);
    if (!r->node_feeder)
        return err_fail (err, err_len, "area %s: out of memory", a->name);
    for (uint32_t i = 0; i < a->n_nodes; i++)
        r->node_feeder[i] = UINT32_MAX;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        r->node_feeder[a->feeder_root[f]] = f;
    for (uint32_t e = 0; e < a->n_edges; e++)
        r->node_feeder[a->edge_to[e]] = a->edge_feeder[e];
    return 0;
}

/* Each feeder's size for resil.feeders: its components, and the customer
 * points and customers on its nodes. 0 / -1. */
static int s_feeder_sizes (rows_t *r, char *err, size_t err_len)
{
    const area_t *a = r->a;
    size_t nf = a->n_feeders ? a->n_feeders : 1;
    r->f_edges = calloc (nf, sizeof *r->f_edges);
    r->f_points = calloc (nf, sizeof *r->f_points);
    r->f_cust = calloc (nf, sizeof *r->f_cust);
    if (!r->f_edges || !r->f_points || !r->f_cust)
        return err_fail (err, err_len, "area %s: out of memory", a->name);
    for (uint32_t e = 0; e < a->n_edges; e++)
        r->f_edges[a->edge_feeder[e]]++;
    for (uint32_t k = 0; k < a->n_customers; k++) {
        uint32_t f = r->node_feeder[a->cust_node[k]];
        if (f != UINT32_MAX) {
            r->f_points[f]++;
            r->f_cust[f] += a->cust_count[k];
        }
    }
    return 0;
}

/* Each sewer node's kind: an outfall unless a conduit leaves it (a
 * junction) or a pump draws from it (a wet well). 0 / -1. */
static int s_sewer_kinds (rows_t *r, char *err, size_t err_len)
{
    const area_t *a = r->a;
    r->sewer_kind = calloc (a->n_sewer_nodes ? a->n_sewer_nodes : 1, 1);
    if (!r->sewer_kind)
        return err_fail (err, err_len, "area %s: out of memory", a->name);
    for (uint32_t n = 0; n < a->n_sewer_nodes; n++)
        r->sewer_kind[n] = 2;
    for (uint32_t k = 0; k < a->n_conduits; k++)
        r->sewer_kind[a->conduit_from[k]] = 0;
    for (uint32_t p = 0; p < a->n_pumps; p++)
        r->sewer_kind[a->pump_node[p]] = 1;
    return 0;
}

/* Appends row i of one table in binary COPY format. */
typedef void (*row_fn_t) (const rows_t *r, uint32_t i, sbuf_t *b);

/* One binary COPY statement sql of n rows, row i written by row. 0 / -1. */
static int s_copy_rows (PGconn *conn, const rows_t *r, const char *sql, const char *step,
                        uint32_t n, row_fn_t row, char *err, size_t err_len)
{
    db_copy_t c;
    if (db_copy_begin_binary (&c, conn, sql, step, err, err_len) != 0)
        return -1;
    int rc = 0;
    for (uint32_t i = 0; rc == 0 && i < n; i++) {
        row (r, i, &c.buf);
        rc = db_copy_row_done (&c, err, err_len);
    }
    return db_copy_close (&c, rc, err, err_len);
}

static void s_node_row (const rows_t *r, uint32_t i, sbuf_t *b)
{
    db_bin_row (b, 4);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) i);
    s_put_feeder (b, r->node_feeder[i]);
    db_bin_point (b, r->srid, r->a->node_x[i], r->a->node_y[i]);
}

static void s_component_row (const rows_t *r, uint32_t e, sbuf_t *b)
{
    const area_t *a = r->a;
    uint32_t u = a->edge_from[e], v = a->edge_to[e];
    double x[2] = {a->node_x[u], a->node_x[v]}, y[2] = {a->node_y[u], a->node_y[v]};
    db_bin_row (b, 11);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) e);
    db_bin_text (b, comp_kind_name (a->edge_kind[e]));
    db_bin_int4 (b, (int32_t) a->edge_feeder[e]);
    db_bin_bool (b, a->edge_overhead[e]);
    db_bin_float4 (b, a->edge_veg[e]);
    db_bin_float8 (b, a->edge_length[e]);
    db_bin_int4 (b, (int32_t) a->edge_patch[e]);
    db_bin_int4 (b, (int32_t) u);
    db_bin_int4 (b, (int32_t) v);
    db_bin_linestring (b, r->srid, x, y, 2);
}

static void s_customer_row (const rows_t *r, uint32_t k, sbuf_t *b)
{
    const area_t *a = r->a;
    db_bin_row (b, 6);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) k);
    db_bin_int4 (b, (int32_t) a->cust_node[k]);
    s_put_feeder (b, r->node_feeder[a->cust_node[k]]);
    db_bin_int4 (b, (int32_t) a->cust_count[k]);
    db_bin_point (b, r->srid, a->cust_x[k], a->cust_y[k]);
}

/* A patch: its axis-aligned box as a closed counter-clockwise ring. */
static void s_patch_row (const rows_t *r, uint32_t p, sbuf_t *b)
{
    db_bin_row (b, 3);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) p);
    db_bin_box (b, r->srid, r->a->patch_box + 4 * (size_t) p);
}

static void s_depot_row (const rows_t *r, uint32_t d, sbuf_t *b)
{
    db_bin_row (b, 3);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) d);
    db_bin_point (b, r->srid, r->a->depot_x[d], r->a->depot_y[d]);
}

static void s_feeder_row (const rows_t *r, uint32_t f, sbuf_t *b)
{
    db_bin_row (b, 6);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) f);
    db_bin_int4 (b, (int32_t) r->a->feeder_root[f]);
    db_bin_int4 (b, (int32_t) r->f_edges[f]);
    db_bin_int4 (b, (int32_t) r->f_points[f]);
    db_bin_int8 (b, (int64_t) r->f_cust[f]);
}

static void s_sewer_node_row (const rows_t *r, uint32_t n, sbuf_t *b)
{
    static const char *const kind_names[] = {"junction", "wet_well", "outfall"};
    db_bin_row (b, 4);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) n);
    db_bin_text (b, kind_names[r->sewer_kind[n]]);
    db_bin_point (b, r->srid, r->a->sewer_x[n], r->a->sewer_y[n]);
}

static void s_conduit_row (const rows_t *r, uint32_t k, sbuf_t *b)
{
    const area_t *a = r->a;
    uint32_t v0 = a->conduit_vert[k];
    db_bin_row (b, 6);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) k);
    db_bin_int4 (b, (int32_t) a->conduit_from[k]);
    db_bin_int4 (b, (int32_t) a->conduit_to[k]);
    db_bin_float8 (b, a->conduit_length[k]);
    db_bin_linestring (b, r->srid, a->vert_x + v0, a->vert_y + v0, a->conduit_vert[k + 1] - v0);
}

static void s_pump_row (const rows_t *r, uint32_t p, sbuf_t *b)
{
    const area_t *a = r->a;
    uint32_t w = a->pump_node[p], bus = a->pump_power_node[p];
    db_bin_row (b, 6);
    db_bin_int4 (b, r->area_id);
    db_bin_int4 (b, (int32_t) p);
    db_bin_int4 (b, (int32_t) w);
    db_bin_int4 (b, (int32_t) bus);
    s_put_feeder (b, r->node_feeder[bus]);
    db_bin_point (b, r->srid, a->sewer_x[w], a->sewer_y[w]);
}

/* Rows of one of the per-area partitions of resil.nodes, components and
 * customers (schemas/009_area_partitions.sql): a fresh table in
 * resil_parts, loaded with no index to maintain, then attached, which
 * builds the parent's indexes (primary key, GiST, feeder) on the loaded
 * rows in one pass each - a third of the cost of updating them row by row.
 * The CHECK on area_id is what lets the attach skip its scan for rows
 * outside the partition; FREEZE, allowed because the table is new in this
 * transaction, spares autovacuum a later pass over every page. With
 * analyse the partition is analysed at once: the spatial joins that follow
 * an import (outage counting, survey points, flood footprints: all on
 * customers) pick plans 10x slower without statistics; the other tables
 * are only ever read by area and id, and autovacuum analyses them soon
 * after. Creating and attaching a partition are the schema owner's rights:
 * the owner's functions resil.new_area_partition and attach_area_partition
 * (schemas/011_roles.sql) do them for a writer login. 0 / -1. */
static int s_store_partition (PGconn *conn, const rows_t *r, const char *table,
                              const char *columns, uint32_t n, row_fn_t row, int analyse,
                              char *err, size_t err_len)
{
    char sql[512], step[96], area[16];
    snprintf (step, sizeof step, "storing resil.%s", table);
    snprintf (area, sizeof area, "%d", (int) r->area_id);
    const char *p[3] = {table, area, analyse ? "true" : "false"};
    PGresult *res = db_exec_params (conn, "SELECT resil.new_area_partition ($1, $2::int)", 2, p,
                                    step, err, err_len);
    if (!res)
        return -1;
    int len = snprintf (sql, sizeof sql, "COPY %s (%s) FROM STDIN (FORMAT binary, FREEZE)",
                        PQgetvalue (res, 0, 0), columns);
    PQclear (res);
    if (len < 0 || (size_t) len >= sizeof sql)
        return err_fail (err, err_len, "%s: the partition's COPY statement is too long", step);
    if (s_copy_rows (conn, r, sql, step, n, row, err, err_len) != 0)
        return -1;
    return db_exec_params_cmd (conn, "SELECT resil.attach_area_partition ($1, $2::int, $3::bool)",
                               3, p, step, err, err_len);
}

/* The power side's rows: nodes, components, customers, patches, depots,
 * and feeders with their sizes, for analysts joining results to feeders. */
static int s_store_area_rows (PGconn *conn, const area_t *a, int32_t area_id, char *err,
                              size_t err_len)
{
    rows_t r = {.a = a, .area_id = area_id, .srid = a->srid};
    int rc = s_node_feeders (&r, err, err_len);
    if (rc == 0)
        rc = s_feeder_sizes (&r, err, err_len);
    if (rc == 0)
        rc = s_store_partition (conn, &r, "nodes", "area_id, node_id, feeder, geom", a->n_nodes,
                                s_node_row, 0, err, err_len);
    if (rc == 0)
        rc = s_store_partition (conn, &r, "components",
                                "area_id, edge_id, kind, feeder, overhead, veg, length_m, "
                                "patch, from_node, to_node, geom",
                                a->n_edges, s_component_row, 0, err, err_len);
    if (rc == 0)
        rc = s_store_partition (conn, &r, "customers",
                                "area_id, cust_id, node_id, feeder, customers, geom",
                                a->n_customers, s_customer_row, 1, err, err_len);
    if (rc == 0)
        rc = s_copy_rows (conn, &r,
                          "COPY resil.patches (area_id, patch_id, geom) FROM STDIN "
                          "(FORMAT binary)",
                          "storing resil.patches", a->n_patches, s_patch_row, err, err_len);
    if (rc == 0)
        rc = s_copy_rows (conn, &r,
                          "COPY resil.depots (area_id, depot_id, geom) FROM STDIN "
                          "(FORMAT binary)",
                          "storing resil.depots", a->n_depots, s_depot_row, err, err_len);
    if (rc == 0)
        rc = s_copy_rows (conn, &r,
                          "COPY resil.feeders (area_id, feeder_id, root_node, n_components, "
                          "n_customer_points, n_customers) FROM STDIN (FORMAT binary)",
                          "storing resil.feeders", a->n_feeders, s_feeder_row, err, err_len);
    s_rows_free (&r);
    return rc;
}

/* The sewer layer's rows (schemas/002_sewer.sql) and its counts on the
 * areas row. The whole area is validated first: the sewer arrays are read
 * through their offsets and indexes, and area_validate is what makes those
 * safe to follow. */
static int s_store_sewer_rows (PGconn *conn, const area_t *a, const char *area_id, char *err,
                               size_t err_len)
{
    char why[256];
    if (area_validate (a, why, sizeof why) != 0)
        return err_fail (err, err_len, "area %s: %s", a->name, why);
    rows_t r = {.a = a, .area_id = (int32_t) strtol (area_id, NULL, 10), .srid = a->srid};
    int rc = s_sewer_kinds (&r, err, err_len);
    if (rc == 0)
        rc = s_node_feeders (&r, err, err_len);
    if (rc == 0)
        rc = s_copy_rows (conn, &r,
                          "COPY resil.sewer_nodes (area_id, sewer_node_id, kind, geom) FROM STDIN "
                          "(FORMAT binary)",
                          "storing resil.sewer_nodes", a->n_sewer_nodes, s_sewer_node_row, err,
                          err_len);
    if (rc == 0)
        rc = s_copy_rows (conn, &r,
                          "COPY resil.conduits (area_id, conduit_id, from_node, to_node, "
                          "length_m, geom) FROM STDIN (FORMAT binary)",
                          "storing resil.conduits", a->n_conduits, s_conduit_row, err, err_len);
    if (rc == 0)
        rc = s_copy_rows (conn, &r,
                          "COPY resil.pumps (area_id, pump_id, sewer_node_id, power_node, "
                          "feeder, geom) FROM STDIN (FORMAT binary)",
                          "storing resil.pumps", a->n_pumps, s_pump_row, err, err_len);
    s_rows_free (&r);
    if (rc != 0)
        return -1;
    char v[4][24];
    snprintf (v[0], sizeof v[0], "%s", area_id);
    snprintf (v[1], sizeof v[1], "%u", a->n_sewer_nodes);
    snprintf (v[2], sizeof v[2], "%u", a->n_conduits);
    snprintf (v[3], sizeof v[3], "%u", a->n_pumps);
    const char *p4[4] = {v[0], v[1], v[2], v[3]};
    return db_exec_params_cmd (conn,
                               "UPDATE resil.areas SET n_sewer_nodes = $2, n_conduits = $3, "
                               "n_pumps = $4 WHERE area_id = $1",
                               4, p4, "storing the sewer counts on resil.areas", err, err_len);
}

/* An area stored before the sewer tables existed (schemas/002_sewer.sql)
 * gets its sewer rows the next time a study on it is stored, so that a
 * database migrated in place is complete. */
int db_area_put (PGconn *conn, const area_t *a, char *area_id, size_t id_len, char *err,
                 size_t err_len)
{
    char cls[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    const char *lk[2] = {cls, a->name};
    /* Two studies storing the same new area at once: the second waits here
     * and then finds the area stored. */
    if (db_exec_params_cmd (conn, "SELECT pg_advisory_xact_lock ($1::int, hashtext ($2))", 2, lk,
                            "storing the area: advisory lock", err, err_len) != 0)
        return -1;
    const char *p1[1] = {a->name};
    PGresult *r = db_exec_params (conn, "SELECT area_id FROM resil.areas WHERE name = $1", 1, p1,
                                  "storing the area: looking it up", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) > 0) {
        snprintf (area_id, id_len, "%s", PQgetvalue (r, 0, 0));
        PQclear (r);
        if (!a->sewer_x)
            return 0;
        const char *pa[1] = {area_id};
        r = db_exec_params (conn, "SELECT 1 FROM resil.sewer_nodes WHERE area_id = $1 LIMIT 1",
                            1, pa, "storing the area: looking up its sewer layer", err, err_len);
        if (!r)
            return -1;
        int stored = PQntuples (r) > 0;
        PQclear (r);
        return stored ? 0 : s_store_sewer_rows (conn, a, area_id, err, err_len);
    }
    PQclear (r);
    char v[8][24];
    snprintf (v[0], sizeof v[0], "%d", (int) a->srid);
    snprintf (v[1], sizeof v[1], "%u", a->n_nodes);
    snprintf (v[2], sizeof v[2], "%u", a->n_edges);
    snprintf (v[3], sizeof v[3], "%u", a->n_feeders);
    snprintf (v[4], sizeof v[4], "%u", a->n_customers);
    snprintf (v[5], sizeof v[5], "%" PRIu64, area_total_customers (a));
    snprintf (v[6], sizeof v[6], "%u", a->n_patches);
    snprintf (v[7], sizeof v[7], "%u", a->n_depots);
    const char *p9[9] = {a->name, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
    r = db_exec_params (conn,
                        "INSERT INTO resil.areas (name, srid, n_nodes, n_components, n_feeders, "
                        "n_customer_points, n_customers, n_patches, n_depots) "
                        "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) RETURNING area_id",
                        9, p9, "storing resil.areas", err, err_len);
    if (!r)
        return -1;
    snprintf (area_id, id_len, "%s", PQgetvalue (r, 0, 0));
    PQclear (r);
    if (s_store_area_rows (conn, a, (int32_t) strtol (area_id, NULL, 10), err, err_len) != 0)
        return -1;
    if (a->sewer_x && s_store_sewer_rows (conn, a, area_id, err, err_len) != 0)
        return -1;
    return 0;
}

/* The public face of db_area_put. An importer that must do more in the same
 * transaction (replacing a sewer layer, checking what is stored) opens it
 * itself; anyone else gets a transaction of their own here. */
int db_store_area (PGconn *conn, const area_t *area, int32_t *area_id, char *err,
                   size_t err_len)
{
    if (!conn || !area) {
        err_set (err, err_len, "db_store_area: missing connection or area");
        return -1;
    }
    if (db_area_check (area, err, err_len) != 0)
        return -1;
    int own = PQtransactionStatus (conn) == PQTRANS_IDLE;
    if (own && db_exec_cmd (conn, "BEGIN", "db_store_area: BEGIN", err, err_len) != 0)
        return -1;
    char id[24];
    int rc = db_area_put (conn, area, id, sizeof id, err, err_len);
    if (rc == 0 && own)
        rc = db_exec_cmd (conn, "COMMIT", "db_store_area: COMMIT", err, err_len);
    if (rc != 0) {
        if (own)
            db_rollback (conn);
        return -1;
    }
    if (area_id)
        *area_id = (int32_t) strtol (id, NULL, 10);
    return 0;
}

