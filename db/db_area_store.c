/*
 * db_area_store.c - storing a study area in PostGIS (db_store_area in db.h,
 * and db_area_check / db_area_put for db_store_study): the resil.areas row,
 * then nodes, components, customers, patches, depots and feeders, and the
 * sewer layer when the area has one, all as geometries in the area's SRID.
 *
 * Rows go through COPY in text format (db_int.h), flushed every megabyte so
 * a city area never sits in memory twice. An area is keyed by its name and
 * stored once: storing it again finds it and leaves it as it is.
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
        sbuf_printf (b, "\\N");
    else
        sbuf_printf (b, "%u", feeder);
}

static int s_store_area_rows (PGconn *conn, const area_t *a, const char *area_id, char *err,
                            size_t err_len)
{
    int rc = 0;
    db_copy_t c;
    int srid = (int) a->srid;
    uint32_t *node_feeder = malloc ((size_t) (a->n_nodes ? a->n_nodes : 1) * sizeof *node_feeder);
    uint32_t *f_edges = calloc (a->n_feeders ? a->n_feeders : 1, sizeof *f_edges);
    uint32_t *f_points = calloc (a->n_feeders ? a->n_feeders : 1, sizeof *f_points);
    uint64_t *f_cust = calloc (a->n_feeders ? a->n_feeders : 1, sizeof *f_cust);
    if (!node_feeder || !f_edges || !f_points || !f_cust) {
        err_set (err, err_len, "area %s: out of memory", a->name);
        rc = -1;
        goto done;
    }
    for (uint32_t i = 0; i < a->n_nodes; i++)
        node_feeder[i] = UINT32_MAX;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        node_feeder[a->feeder_root[f]] = f;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        node_feeder[a->edge_to[e]] = a->edge_feeder[e];
        f_edges[a->edge_feeder[e]]++;
    }
    for (uint32_t k = 0; k < a->n_customers; k++) {
        uint32_t f = node_feeder[a->cust_node[k]];
        if (f != UINT32_MAX) {
            f_points[f]++;
            f_cust[f] += a->cust_count[k];
        }
    }

    /* Nodes. */
    rc = db_copy_begin (&c, conn, "COPY resil.nodes (area_id, node_id, feeder, geom) FROM STDIN",
                        "storing resil.nodes", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t i = 0; rc == 0 && i < a->n_nodes; i++) {
        sbuf_printf (&c.buf, "%s\t%u\t", area_id, i);
        s_put_feeder (&c.buf, node_feeder[i]);
        sbuf_printf (&c.buf, "\tSRID=%d;POINT(%.17g %.17g)\n", srid, a->node_x[i], a->node_y[i]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Components. */
    rc = db_copy_begin (&c, conn,
                        "COPY resil.components (area_id, edge_id, kind, feeder, overhead, veg, "
                        "length_m, patch, from_node, to_node, geom) FROM STDIN",
                        "storing resil.components", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t e = 0; rc == 0 && e < a->n_edges; e++) {
        uint32_t u = a->edge_from[e], v = a->edge_to[e];
        sbuf_printf (&c.buf, "%s\t%u\t%s\t%u\t%s\t%.9g\t%.17g\t%u\t%u\t%u\t"
                             "SRID=%d;LINESTRING(%.17g %.17g,%.17g %.17g)\n",
                     area_id, e, comp_kind_name (a->edge_kind[e]), a->edge_feeder[e],
                     db_bool_text (a->edge_overhead[e]), (double) a->edge_veg[e], a->edge_length[e],
                     a->edge_patch[e], u, v, srid, a->node_x[u], a->node_y[u], a->node_x[v],
                     a->node_y[v]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Customers. */
    rc = db_copy_begin (&c, conn,
                        "COPY resil.customers (area_id, cust_id, node_id, feeder, customers, geom) "
                        "FROM STDIN",
                        "storing resil.customers", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t k = 0; rc == 0 && k < a->n_customers; k++) {
        uint32_t f = node_feeder[a->cust_node[k]];
        sbuf_printf (&c.buf, "%s\t%u\t%u\t", area_id, k, a->cust_node[k]);
        s_put_feeder (&c.buf, f);
        sbuf_printf (&c.buf, "\t%u\tSRID=%d;POINT(%.17g %.17g)\n", a->cust_count[k], srid,
                     a->cust_x[k], a->cust_y[k]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Patches: axis-aligned boxes as closed counter-clockwise rings. */
    rc = db_copy_begin (&c, conn, "COPY resil.patches (area_id, patch_id, geom) FROM STDIN",
                        "storing resil.patches", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t p = 0; rc == 0 && p < a->n_patches; p++) {
        const double *b = a->patch_box + 4 * (size_t) p;
        sbuf_printf (&c.buf,
                     "%s\t%u\tSRID=%d;POLYGON((%.17g %.17g,%.17g %.17g,%.17g %.17g,"
                     "%.17g %.17g,%.17g %.17g))\n",
                     area_id, p, srid, b[0], b[1], b[2], b[1], b[2], b[3], b[0], b[3], b[0], b[1]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Depots. */
    rc = db_copy_begin (&c, conn, "COPY resil.depots (area_id, depot_id, geom) FROM STDIN",
                        "storing resil.depots", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t d = 0; rc == 0 && d < a->n_depots; d++) {
        sbuf_printf (&c.buf, "%s\t%u\tSRID=%d;POINT(%.17g %.17g)\n", area_id, d, srid,
                     a->depot_x[d], a->depot_y[d]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    /* Feeders with their sizes, for analysts joining results to feeders. */
    rc = db_copy_begin (&c, conn,
                        "COPY resil.feeders (area_id, feeder_id, root_node, n_components, "
                        "n_customer_points, n_customers) FROM STDIN",
                        "storing resil.feeders", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t f = 0; rc == 0 && f < a->n_feeders; f++) {
        sbuf_printf (&c.buf, "%s\t%u\t%u\t%u\t%u\t%" PRIu64 "\n", area_id, f, a->feeder_root[f],
                     f_edges[f], f_points[f], f_cust[f]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);

done:
    free (node_feeder);
    free (f_edges);
    free (f_points);
    free (f_cust);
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
    if (area_validate (a, why, sizeof why) != 0) {
        err_set (err, err_len, "area %s: %s", a->name, why);
        return -1;
    }
    int rc = 0;
    db_copy_t c;
    int srid = (int) a->srid;
    size_t ns = a->n_sewer_nodes ? a->n_sewer_nodes : 1;
    uint8_t *kind = calloc (ns, 1); /* 0 junction, 1 wet well, 2 outfall */
    uint32_t *node_feeder = malloc ((size_t) (a->n_nodes ? a->n_nodes : 1) * sizeof *node_feeder);
    if (!kind || !node_feeder) {
        err_set (err, err_len, "area %s: out of memory", a->name);
        rc = -1;
        goto done;
    }
    for (uint32_t i = 0; i < a->n_nodes; i++)
        node_feeder[i] = UINT32_MAX;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        node_feeder[a->feeder_root[f]] = f;
    for (uint32_t e = 0; e < a->n_edges; e++)
        node_feeder[a->edge_to[e]] = a->edge_feeder[e];
    for (uint32_t n = 0; n < a->n_sewer_nodes; n++)
        kind[n] = 2;
    for (uint32_t k = 0; k < a->n_conduits; k++)
        kind[a->conduit_from[k]] = 0;
    for (uint32_t p = 0; p < a->n_pumps; p++)
        kind[a->pump_node[p]] = 1;

    static const char *const kind_names[] = {"junction", "wet_well", "outfall"};
    rc = db_copy_begin (&c, conn,
                        "COPY resil.sewer_nodes (area_id, sewer_node_id, kind, geom) FROM STDIN",
                        "storing resil.sewer_nodes", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t n = 0; rc == 0 && n < a->n_sewer_nodes; n++) {
        sbuf_printf (&c.buf, "%s\t%u\t%s\tSRID=%d;POINT(%.17g %.17g)\n", area_id, n,
                     kind_names[kind[n]], srid, a->sewer_x[n], a->sewer_y[n]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    rc = db_copy_begin (&c, conn,
                        "COPY resil.conduits (area_id, conduit_id, from_node, to_node, length_m, "
                        "geom) FROM STDIN",
                        "storing resil.conduits", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t k = 0; rc == 0 && k < a->n_conduits; k++) {
        sbuf_printf (&c.buf, "%s\t%u\t%u\t%u\t%.17g\tSRID=%d;LINESTRING(", area_id, k,
                     a->conduit_from[k], a->conduit_to[k], a->conduit_length[k], srid);
        for (uint32_t v = a->conduit_vert[k]; v < a->conduit_vert[k + 1]; v++)
            sbuf_printf (&c.buf, "%s%.17g %.17g", v > a->conduit_vert[k] ? "," : "",
                         a->vert_x[v], a->vert_y[v]);
        sbuf_printf (&c.buf, ")\n");
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    rc = db_copy_begin (&c, conn,
                        "COPY resil.pumps (area_id, pump_id, sewer_node_id, power_node, feeder, "
                        "geom) FROM STDIN",
                        "storing resil.pumps", err, err_len);
    if (rc != 0)
        goto done;
    for (uint32_t p = 0; rc == 0 && p < a->n_pumps; p++) {
        uint32_t w = a->pump_node[p], bus = a->pump_power_node[p];
        sbuf_printf (&c.buf, "%s\t%u\t%u\t%u\t", area_id, p, w, bus);
        s_put_feeder (&c.buf, node_feeder[bus]);
        sbuf_printf (&c.buf, "\tSRID=%d;POINT(%.17g %.17g)\n", srid, a->sewer_x[w],
                     a->sewer_y[w]);
        rc = db_copy_row_done (&c, err, err_len);
    }
    rc = db_copy_close (&c, rc, err, err_len);
    if (rc != 0)
        goto done;

    char v[4][24];
    snprintf (v[0], sizeof v[0], "%s", area_id);
    snprintf (v[1], sizeof v[1], "%u", a->n_sewer_nodes);
    snprintf (v[2], sizeof v[2], "%u", a->n_conduits);
    snprintf (v[3], sizeof v[3], "%u", a->n_pumps);
    const char *p4[4] = {v[0], v[1], v[2], v[3]};
    rc = db_exec_params_cmd (conn,
                             "UPDATE resil.areas SET n_sewer_nodes = $2, n_conduits = $3, "
                             "n_pumps = $4 WHERE area_id = $1",
                             4, p4, "storing the sewer counts on resil.areas", err, err_len);
done:
    free (kind);
    free (node_feeder);
    return rc;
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
    if (s_store_area_rows (conn, a, area_id, err, err_len) != 0)
        return -1;
    if (a->sewer_x && s_store_sewer_rows (conn, a, area_id, err, err_len) != 0)
        return -1;
    /* A bulk load leaves the planner without statistics until autovacuum
     * runs; the spatial joins that follow an import (outage counting) then
     * pick plans that are 10x slower. ANALYZE samples, so this is cheap. */
    return db_exec_cmd (conn, "ANALYZE resil.nodes, resil.components, resil.customers",
                        "storing the area: ANALYZE", err, err_len);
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

