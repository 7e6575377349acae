/*
 * db_area.c - a stored study area read back into an area_t (see db_area.h).
 *
 * Every table is read ordered by its id and checked to hold exactly the ids
 * 0..n-1 the resil.areas row counts, so a table damaged by hand is an error
 * naming it rather than an area with holes.
 */
#include "db_area.h"
#include "db_int.h"
#include "errmsg.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Stored area names for an error message: "a, b, c" or a hint. */
static void s_stored_names (PGconn *conn, char *buf, size_t len)
{
    char ignore[64];
    buf[0] = '\0';
    PGresult *r = db_exec_params (conn, "SELECT name FROM resil.areas ORDER BY name", 0, NULL,
                                  "listing areas", ignore, sizeof ignore);
    if (!r) {
        snprintf (buf, len, "cannot list them");
        return;
    }
    int n = PQntuples (r);
    for (int i = 0; i < n; i++) {
        if (i)
            strncat (buf, ", ", len - strlen (buf) - 1);
        strncat (buf, PQgetvalue (r, i, 0), len - strlen (buf) - 1);
    }
    if (n == 0)
        snprintf (buf, len, "none: import one with resil import opendss");
    PQclear (r);
}

int db_area_id (PGconn *conn, const char *name, int32_t *area_id, char *err,
                size_t err_len)
{
    if (!conn || !name || !*name) {
        err_set (err, err_len, "area: missing connection or name");
        return -1;
    }
    const char *p[1] = {name};
    PGresult *r = db_exec_params (conn, "SELECT area_id FROM resil.areas WHERE name = $1", 1, p,
                                  "looking up the area", err, err_len);
    if (!r)
        return -1;
    if (PQntuples (r) == 0) {
        PQclear (r);
        char names[1024];
        s_stored_names (conn, names, sizeof names);
        err_set (err, err_len, "area \"%s\" is not stored (stored areas: %s)", name, names);
        return -1;
    }
    *area_id = (int32_t) strtol (PQgetvalue (r, 0, 0), NULL, 10);
    PQclear (r);
    return 0;
}

/* Field parsers: the store wrote every value, so a value that does not
 * parse means the table was changed by hand; *bad records it. */
static double s_fd (const PGresult *r, int row, int col, int *bad)
{
    if (PQgetisnull (r, row, col)) {
        *bad = 1;
        return 0;
    }
    char *end;
    errno = 0;
    double v = strtod (PQgetvalue (r, row, col), &end);
    if (*end || errno == ERANGE || !isfinite (v))
        *bad = 1;
    return v;
}

static uint32_t s_fu (const PGresult *r, int row, int col, int *bad)
{
    if (PQgetisnull (r, row, col)) {
        *bad = 1;
        return 0;
    }
    char *end;
    errno = 0;
    long long v = strtoll (PQgetvalue (r, row, col), &end, 10);
    if (*end || errno == ERANGE || v < 0 || v > (long long) UINT32_MAX)
        *bad = 1;
    return (uint32_t) v;
}

/* Runs a per-area table query and checks it returned want rows whose
 * column 0 is 0..want-1 in order. */
static PGresult *s_rows (PGconn *conn, const char *sql, const char *id, uint32_t want,
                       const char *table, char *err, size_t err_len)
{
    const char *p[1] = {id};
    char step[96];
    snprintf (step, sizeof step, "loading %s", table);
    PGresult *r = db_exec_params (conn, sql, 1, p, step, err, err_len);
    if (!r)
        return NULL;
    if ((uint32_t) PQntuples (r) != want) {
        err_set (err, err_len, "loading %s: %d rows, the area's row in resil.areas says %u",
                 table, PQntuples (r), want);
        PQclear (r);
        return NULL;
    }
    for (uint32_t i = 0; i < want; i++) {
        int bad = 0;
        if (s_fu (r, (int) i, 0, &bad) != i || bad) {
            err_set (err, err_len, "loading %s: ids are not 0..%u (row %u holds %s)", table,
                     want - 1, i, PQgetvalue (r, (int) i, 0));
            PQclear (r);
            return NULL;
        }
    }
    return r;
}

static int s_load_power (PGconn *conn, const char *id, area_t *a, char *err, size_t err_len)
{
    int bad = 0;
    PGresult *r = s_rows (conn,
                        "SELECT node_id, ST_X (geom), ST_Y (geom) FROM resil.nodes "
                        "WHERE area_id = $1 ORDER BY node_id",
                        id, a->n_nodes, "resil.nodes", err, err_len);
    if (!r)
        return -1;
    for (uint32_t i = 0; i < a->n_nodes; i++) {
        a->node_x[i] = s_fd (r, (int) i, 1, &bad);
        a->node_y[i] = s_fd (r, (int) i, 2, &bad);
    }
    PQclear (r);

    r = s_rows (conn,
              "SELECT edge_id, kind, feeder, overhead, veg, length_m, patch, from_node, "
              "to_node FROM resil.components WHERE area_id = $1 ORDER BY edge_id",
              id, a->n_edges, "resil.components", err, err_len);
    if (!r)
        return -1;
    for (uint32_t e = 0; e < a->n_edges && !bad; e++) {
        int row = (int) e;
        int k = comp_kind_from_name (PQgetvalue (r, row, 1));
        if (k < 0)
            bad = 1;
        a->edge_kind[e] = (uint8_t) (k < 0 ? 0 : k);
        a->edge_feeder[e] = s_fu (r, row, 2, &bad);
        a->edge_overhead[e] = PQgetvalue (r, row, 3)[0] == 't';
        a->edge_veg[e] = strtof (PQgetvalue (r, row, 4), NULL);
        a->edge_length[e] = s_fd (r, row, 5, &bad);
        a->edge_patch[e] = s_fu (r, row, 6, &bad);
        a->edge_from[e] = s_fu (r, row, 7, &bad);
        a->edge_to[e] = s_fu (r, row, 8, &bad);
    }
    PQclear (r);
    if (bad) {
        err_set (err, err_len, "loading resil.components: a value does not parse");
        return -1;
    }

    r = s_rows (conn,
              "SELECT feeder_id, root_node FROM resil.feeders WHERE area_id = $1 "
              "ORDER BY feeder_id",
              id, a->n_feeders, "resil.feeders", err, err_len);
    if (!r)
        return -1;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        a->feeder_root[f] = s_fu (r, (int) f, 1, &bad);
    PQclear (r);

    r = s_rows (conn,
              "SELECT cust_id, node_id, customers, ST_X (geom), ST_Y (geom) "
              "FROM resil.customers WHERE area_id = $1 ORDER BY cust_id",
              id, a->n_customers, "resil.customers", err, err_len);
    if (!r)
        return -1;
    for (uint32_t c = 0; c < a->n_customers; c++) {
        a->cust_node[c] = s_fu (r, (int) c, 1, &bad);
        a->cust_count[c] = s_fu (r, (int) c, 2, &bad);
        a->cust_x[c] = s_fd (r, (int) c, 3, &bad);
        a->cust_y[c] = s_fd (r, (int) c, 4, &bad);
    }
    PQclear (r);

    /* The store writes each box as the ring x0 y0, x1 y0, x1 y1, x0 y1; its
     * first and third vertices give the box back exactly. */
    r = s_rows (conn,
              "SELECT patch_id, ST_X (ST_PointN (ST_ExteriorRing (geom), 1)), "
              "ST_Y (ST_PointN (ST_ExteriorRing (geom), 1)), "
              "ST_X (ST_PointN (ST_ExteriorRing (geom), 3)), "
              "ST_Y (ST_PointN (ST_ExteriorRing (geom), 3)) "
              "FROM resil.patches WHERE area_id = $1 ORDER BY patch_id",
              id, a->n_patches, "resil.patches", err, err_len);
    if (!r)
        return -1;
    for (uint32_t p = 0; p < a->n_patches; p++)
        for (int j = 0; j < 4; j++)
            a->patch_box[4 * (size_t) p + (size_t) j] = s_fd (r, (int) p, 1 + j, &bad);
    PQclear (r);

    r = s_rows (conn,
              "SELECT depot_id, ST_X (geom), ST_Y (geom) FROM resil.depots "
              "WHERE area_id = $1 ORDER BY depot_id",
              id, a->n_depots, "resil.depots", err, err_len);
    if (!r)
        return -1;
    for (uint32_t d = 0; d < a->n_depots; d++) {
        a->depot_x[d] = s_fd (r, (int) d, 1, &bad);
        a->depot_y[d] = s_fd (r, (int) d, 2, &bad);
    }
    PQclear (r);
    if (bad) {
        err_set (err, err_len, "area %s: a stored value does not parse", a->name);
        return -1;
    }
    return 0;
}

static int s_load_sewer (PGconn *conn, const char *id, area_t *a, uint32_t n_sewer,
                       uint32_t n_conduits, uint32_t n_pumps, char *err, size_t err_len)
{
    int bad = 0;
    const char *p[1] = {id};
    PGresult *r = db_exec_params (conn,
                                  "SELECT count(*) FROM resil.conduits c, "
                                  "LATERAL ST_DumpPoints (c.geom) d WHERE c.area_id = $1",
                                  1, p, "loading resil.conduits: counting vertices", err, err_len);
    if (!r)
        return -1;
    uint32_t n_vert = s_fu (r, 0, 0, &bad);
    PQclear (r);
    if (area_add_sewer (a, n_sewer, n_conduits, n_vert, n_pumps) != 0) {
        err_set (err, err_len, "area %s: out of memory for its sewer layer", a->name);
        return -1;
    }
    r = s_rows (conn,
              "SELECT sewer_node_id, ST_X (geom), ST_Y (geom) FROM resil.sewer_nodes "
              "WHERE area_id = $1 ORDER BY sewer_node_id",
              id, n_sewer, "resil.sewer_nodes", err, err_len);
    if (!r)
        return -1;
    for (uint32_t i = 0; i < n_sewer; i++) {
        a->sewer_x[i] = s_fd (r, (int) i, 1, &bad);
        a->sewer_y[i] = s_fd (r, (int) i, 2, &bad);
    }
    PQclear (r);

    r = s_rows (conn,
              "SELECT conduit_id, from_node, to_node, length_m, ST_NPoints (geom) "
              "FROM resil.conduits WHERE area_id = $1 ORDER BY conduit_id",
              id, n_conduits, "resil.conduits", err, err_len);
    if (!r)
        return -1;
    uint32_t off = 0;
    for (uint32_t k = 0; k < n_conduits; k++) {
        a->conduit_from[k] = s_fu (r, (int) k, 1, &bad);
        a->conduit_to[k] = s_fu (r, (int) k, 2, &bad);
        a->conduit_length[k] = s_fd (r, (int) k, 3, &bad);
        a->conduit_vert[k] = off;
        off += s_fu (r, (int) k, 4, &bad);
    }
    a->conduit_vert[n_conduits] = off;
    PQclear (r);
    if (off != n_vert) {
        err_set (err, err_len, "loading resil.conduits: vertex counts disagree (%u, %u)", off,
                 n_vert);
        return -1;
    }
    r = db_exec_params (conn,
                        "SELECT ST_X (d.geom), ST_Y (d.geom) FROM resil.conduits c, "
                        "LATERAL ST_DumpPoints (c.geom) d WHERE c.area_id = $1 "
                        "ORDER BY c.conduit_id, d.path[1]",
                        1, p, "loading conduit vertices", err, err_len);
    if (!r)
        return -1;
    if ((uint32_t) PQntuples (r) != n_vert) {
        err_set (err, err_len, "loading conduit vertices: %d rows, expected %u", PQntuples (r),
                 n_vert);
        PQclear (r);
        return -1;
    }
    for (uint32_t v = 0; v < n_vert; v++) {
        a->vert_x[v] = s_fd (r, (int) v, 0, &bad);
        a->vert_y[v] = s_fd (r, (int) v, 1, &bad);
    }
    PQclear (r);

    r = s_rows (conn,
              "SELECT pump_id, sewer_node_id, power_node FROM resil.pumps "
              "WHERE area_id = $1 ORDER BY pump_id",
              id, n_pumps, "resil.pumps", err, err_len);
    if (!r)
        return -1;
    for (uint32_t q = 0; q < n_pumps; q++) {
        a->pump_node[q] = s_fu (r, (int) q, 1, &bad);
        a->pump_power_node[q] = s_fu (r, (int) q, 2, &bad);
    }
    PQclear (r);
    if (bad) {
        err_set (err, err_len, "area %s: a stored sewer value does not parse", a->name);
        return -1;
    }
    return 0;
}

int db_load_area (PGconn *conn, const char *name, area_t **out, int32_t *area_id,
                  char *err, size_t err_len)
{
    area_t *a = NULL;
    int32_t aid = 0;
    *out = NULL;
    if (db_area_id (conn, name, &aid, err, err_len) != 0)
        return -1;
    char id[16];
    snprintf (id, sizeof id, "%d", (int) aid);
    const char *p[1] = {id};
    PGresult *r = db_exec_params (
        conn,
        "SELECT srid, n_nodes, n_components, n_feeders, n_customer_points, "
        "n_patches, n_depots, n_sewer_nodes, n_conduits, n_pumps "
        "FROM resil.areas WHERE area_id = $1",
        1, p, "loading resil.areas", err, err_len);
    if (!r)
        return -1;
    int bad = 0;
    uint32_t v[10];
    for (int j = 0; j < 10; j++)
        v[j] = s_fu (r, 0, j, &bad);
    PQclear (r);
    if (bad) {
        err_set (err, err_len, "area %s: its resil.areas row has a bad count", name);
        return -1;
    }
    a = area_new (v[1], v[2], v[3], v[4], v[5], v[6]);
    if (!a) {
        err_set (err, err_len, "area %s: out of memory", name);
        return -1;
    }
    snprintf (a->name, sizeof a->name, "%s", name);
    a->srid = (int32_t) v[0];
    if (s_load_power (conn, id, a, err, err_len) != 0)
        goto fail;
    if ((v[7] || v[8] || v[9])
        && s_load_sewer (conn, id, a, v[7], v[8], v[9], err, err_len) != 0)
        goto fail;
    char why[512];
    if (area_validate (a, why, sizeof why) != 0) {
        err_set (err, err_len, "area %s as stored is not valid: %s", name, why);
        goto fail;
    }
    *out = a;
    if (area_id)
        *area_id = aid;
    return 0;
fail:
    area_destroy (&a);
    return -1;
}
