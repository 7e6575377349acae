/*
 * db_import.c - the rows `resil import` stores beside areas and events
 * (db_import.h).
 */
#include "db_import.h"
#include "db.h"
#include "db_area.h"
#include "db_int.h"
#include "errmsg.h"

#include <stdlib.h>
#include <string.h>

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

/* Inside the transaction, under the name's lock: the area stored, found
 * unchanged, or refused. */
static int s_put_area (PGconn *conn, const area_t *a, int32_t *area_id, bool *unchanged,
                       char *err, size_t err_len)
{
    char cls[16];
    snprintf (cls, sizeof cls, "%d", DB_LOCK_CLASS);
    const char *lk[2] = {cls, a->name};
    if (db_exec_params_cmd (conn, "SELECT pg_advisory_xact_lock ($1::int, hashtext ($2))", 2, lk,
                            "importing the area: advisory lock", err, err_len) != 0)
        return -1;
    if (db_area_id (conn, a->name, area_id, err, err_len) != 0)
        return db_store_area (conn, a, area_id, err, err_len);
    area_t *old = NULL;
    if (db_load_area (conn, a->name, &old, NULL, err, err_len) != 0)
        return -1;
    bool same = s_same_power (old, a);
    area_destroy (&old);
    if (!same)
        return err_fail (err, err_len, "area \"%s\" is already stored (area_id %d) with another "
                         "network; choose another --name", a->name, (int) *area_id);
    *unchanged = true;
    return 0;
}

int db_import_area (PGconn *conn, const area_t *a, int32_t *area_id, bool *unchanged,
                    char *err, size_t err_len)
{
    *unchanged = false;
    *area_id = 0;
    if (db_exec_cmd (conn, "BEGIN", "importing the area: BEGIN", err, err_len) != 0)
        return -1;
    if (s_put_area (conn, a, area_id, unchanged, err, err_len) != 0
        || db_exec_cmd (conn, "COMMIT", "importing the area: COMMIT", err, err_len) != 0) {
        db_rollback (conn);
        return -1;
    }
    return 0;
}

/* Inside the transaction: the id of the area stored under name, and its
 * row lock. */
static int s_lock_area (PGconn *conn, const char *name, int32_t *area_id, char *err,
                        size_t err_len)
{
    if (db_area_id (conn, name, area_id, err, err_len) != 0)
        return -1;
    char id[16];
    snprintf (id, sizeof id, "%d", (int) *area_id);
    const char *p[1] = {id};
    return db_exec_params_cmd (conn, "SELECT 1 FROM resil.areas WHERE area_id = $1 FOR UPDATE",
                               1, p, "import: locking the area", err, err_len);
}

int db_import_begin (PGconn *conn, const char *name, int32_t *area_id, char *err,
                     size_t err_len)
{
    if (db_exec_cmd (conn, "BEGIN", "import: BEGIN", err, err_len) != 0)
        return -1;
    if (s_lock_area (conn, name, area_id, err, err_len) != 0) {
        db_rollback (conn);
        return -1;
    }
    return 0;
}

int db_import_commit (PGconn *conn, char *err, size_t err_len)
{
    return db_exec_cmd (conn, "COMMIT", "import: COMMIT", err, err_len);
}

void db_import_rollback (PGconn *conn)
{
    db_rollback (conn);
}

int db_import_replace_sewer (PGconn *conn, int32_t area_id, const area_t *a, char *err,
                             size_t err_len)
{
    char id[16];
    snprintf (id, sizeof id, "%d", (int) area_id);
    const char *p[1] = {id};
    if (db_exec_params_cmd (conn, "DELETE FROM resil.sewer_nodes WHERE area_id = $1", 1, p,
                            "replacing the sewer: deleting its nodes", err, err_len) != 0
        || db_exec_params_cmd (conn, "DELETE FROM resil.conduits WHERE area_id = $1", 1, p,
                               "replacing the sewer: deleting its conduits", err, err_len) != 0
        || db_exec_params_cmd (conn, "DELETE FROM resil.pumps WHERE area_id = $1", 1, p,
                               "replacing the sewer: deleting its pumps", err, err_len) != 0)
        return -1;
    return db_store_area (conn, a, NULL, err, err_len);
}

/* v as a PostgreSQL float8[] literal ("{1.5,2}", %.17g round-trips). */
static void s_double_array (sbuf_t *b, const double *v, size_t n)
{
    sbuf_printf (b, "{");
    for (size_t i = 0; i < n; i++)
        sbuf_printf (b, i ? ",%.17g" : "%.17g", v[i]);
    sbuf_printf (b, "}");
}

/* Inside the transaction: s stored as the points of the area (which has
 * none now), joined to the feeders of their nearest customers, and
 * counted. */
static int s_insert_survey (PGconn *conn, const char *ids, const survey_t *s,
                            const char *source, db_survey_summary_t *sum, char *err,
                            size_t err_len)
{
    sbuf_t ax = {0}, ay = {0}, ar = {0};
    s_double_array (&ax, s->x, s->n);
    s_double_array (&ay, s->y, s->n);
    s_double_array (&ar, s->r, s->n);
    int rc = -1;
    PGresult *r = NULL;
    if (ax.failed || ay.failed || ar.failed) {
        err_set (err, err_len, "survey: out of memory");
        goto done;
    }
    const char *p1[1] = {ids};
    const char *p6[6] = {ids, ax.data, ay.data, ar.data, source, db_bool_text (s->geo)};
    /* The feeder is that of the nearest customer point (KNN over the
     * customers' GiST index). */
    if (db_exec_params_cmd (conn,
             "INSERT INTO resil.survey_points (area_id, point_id, response, source, geom) "
             "SELECT $1, t.i - 1, t.r, $5, CASE WHEN $6::boolean "
             "THEN ST_Transform (ST_SetSRID (ST_MakePoint (t.x, t.y), 4326), a.srid) "
             "ELSE ST_SetSRID (ST_MakePoint (t.x, t.y), a.srid) END "
             "FROM resil.areas a, unnest ($2::float8[], $3::float8[], $4::float8[]) "
             "WITH ORDINALITY AS t (x, y, r, i) WHERE a.area_id = $1",
             6, p6, "survey: storing the points", err, err_len) != 0
        || db_exec_params_cmd (conn,
             "UPDATE resil.survey_points s SET feeder = n.feeder, nearest_cust = n.cust_id, "
             "distance_m = ST_Distance (n.geom, s.geom) FROM resil.survey_points s2 "
             "CROSS JOIN LATERAL (SELECT c.feeder, c.cust_id, c.geom FROM resil.customers c "
             "WHERE c.area_id = s2.area_id ORDER BY c.geom <-> s2.geom LIMIT 1) n "
             "WHERE s.area_id = $1 AND s2.area_id = $1 AND s2.point_id = s.point_id",
             1, p1, "survey: joining the points to feeders", err, err_len) != 0)
        goto done;
    r = db_exec_params (conn,
                        "SELECT count(*), count(feeder), count(DISTINCT feeder), "
                        "coalesce (round (max (distance_m)::numeric, 1)::text, '-'), "
                        "count(*) FILTER (WHERE NOT EXISTS (SELECT 1 FROM resil.patches p "
                        "WHERE p.area_id = s.area_id AND ST_Intersects (p.geom, s.geom))) "
                        "FROM resil.survey_points s WHERE area_id = $1",
                        1, p1, "survey: counting the points", err, err_len);
    if (!r)
        goto done;
    sum->points = strtol (PQgetvalue (r, 0, 0), NULL, 10);
    sum->joined = strtol (PQgetvalue (r, 0, 1), NULL, 10);
    sum->feeders = strtol (PQgetvalue (r, 0, 2), NULL, 10);
    snprintf (sum->max_distance_m, sizeof sum->max_distance_m, "%s", PQgetvalue (r, 0, 3));
    sum->outside_patches = strtol (PQgetvalue (r, 0, 4), NULL, 10);
    rc = 0;
done:
    PQclear (r);
    sbuf_free (&ax);
    sbuf_free (&ay);
    sbuf_free (&ar);
    return rc;
}

/* Inside the transaction: the area's points replaced by s. */
static int s_put_survey (PGconn *conn, const char *ids, const survey_t *s, const char *source,
                         db_survey_summary_t *sum, char *err, size_t err_len)
{
    const char *p1[1] = {ids};
    if (db_exec_params_cmd (conn, "DELETE FROM resil.survey_points WHERE area_id = $1", 1, p1,
                            "survey: deleting the old points", err, err_len) != 0)
        return -1;
    return s_insert_survey (conn, ids, s, source, sum, err, err_len);
}

int db_survey_count (PGconn *conn, const char *area_name, long *n, char *err, size_t err_len)
{
    *n = 0;
    const char *p1[1] = {area_name};
    PGresult *r = db_exec_params (conn,
                                  "SELECT count (*) FROM resil.survey_points p"
                                  " JOIN resil.areas a USING (area_id) WHERE a.name = $1",
                                  1, p1, "survey: counting the area's points", err, err_len);
    if (!r)
        return -1;
    *n = strtol (PQgetvalue (r, 0, 0), NULL, 10);
    PQclear (r);
    return 0;
}

int db_put_survey_if_none (PGconn *conn, const char *area_id, const survey_t *s,
                           const char *source, db_survey_summary_t *sum, char *err,
                           size_t err_len)
{
    memset (sum, 0, sizeof *sum);
    snprintf (sum->max_distance_m, sizeof sum->max_distance_m, "-");
    const char *p1[1] = {area_id};
    PGresult *r = db_exec_params (conn,
                                  "SELECT 1 FROM resil.survey_points WHERE area_id = $1 LIMIT 1",
                                  1, p1, "survey: looking for the area's points", err, err_len);
    if (!r)
        return -1;
    int has = PQntuples (r) > 0;
    PQclear (r);
    if (has || s->n == 0)
        return 0;
    return s_insert_survey (conn, area_id, s, source, sum, err, err_len);
}

int db_import_survey (PGconn *conn, const char *area_name, const survey_t *s,
                      const char *source, db_survey_summary_t *sum, char *err, size_t err_len)
{
    memset (sum, 0, sizeof *sum);
    int32_t id = 0;
    if (db_import_begin (conn, area_name, &id, err, err_len) != 0)
        return -1;
    char ids[16];
    snprintf (ids, sizeof ids, "%d", (int) id);
    if (s_put_survey (conn, ids, s, source, sum, err, err_len) != 0
        || db_import_commit (conn, err, err_len) != 0) {
        db_rollback (conn);
        return -1;
    }
    return 0;
}

int db_import_print_curated (PGconn *conn, const char *area_name, FILE *out, char *err,
                             size_t err_len)
{
    const char *p[1] = {area_name};
    PGresult *r = db_exec_params (conn,
                                  "SELECT e.name, to_char (e.start_time AT TIME ZONE 'UTC', "
                                  "'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"'), e.n_hours, e.obs_peak, "
                                  "e.obs_duration, e.obs_auc, c.gust IS NOT NULL "
                                  "FROM resil.curated_events e JOIN resil.areas a USING (area_id) "
                                  "LEFT JOIN resil.catalogue_events c "
                                  "ON c.area_id = e.area_id AND c.name = e.name "
                                  "WHERE a.name = $1 ORDER BY e.event_no",
                                  1, p, "listing the curated events", err, err_len);
    if (!r)
        return -1;
    for (int i = 0; i < PQntuples (r); i++)
        fprintf (out, "event: %s start=%s hours=%s peak=%s duration=%s auc=%s weather=%s\n",
                 PQgetvalue (r, i, 0), PQgetvalue (r, i, 1), PQgetvalue (r, i, 2),
                 PQgetvalue (r, i, 3), PQgetvalue (r, i, 4), PQgetvalue (r, i, 5),
                 PQgetvalue (r, i, 6)[0] == 't' ? "yes" : "no (run resil import weather)");
    PQclear (r);
    return 0;
}
