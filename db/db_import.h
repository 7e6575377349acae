/*
 * db_import.h - what `resil import` stores beside the areas and events of
 * db.h and catalogue.h: an imported power area under its name, a
 * replacement sewer layer, survey points joined to feeders, and the list of
 * curated events an outage import left (docs/import.md).
 *
 * An import that reads what it replaces (swmm: the area and its old sewer)
 * runs between db_import_begin and db_import_commit, holding the area's row
 * lock so that two imports onto one area do not interleave; the others are
 * one transaction each. Same conventions as db.h: PQexecParams with $n
 * parameters, 0 / -1 with "step: reason" in err, the connection borrowed;
 * a failed call leaves every table as it was (after db_import_rollback for
 * the begin/commit pair).
 */
#ifndef RESIL_DB_IMPORT_H
#define RESIL_DB_IMPORT_H

#include "area.h"
#include "survey.h"

#include <libpq-fe.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* Stores an imported area under its name, in one transaction: a new name
 * is stored; a name already stored with the same power graph, customers,
 * patches and depots (the sewer layer aside) is left as it is and
 * *unchanged set, since importing the same circuit again is harmless; a
 * name stored with another network is refused ("already stored ... with
 * another network"), since areas are keyed by name and the old one would
 * silently stay. *area_id gets the area's id. Borrows a. */
int db_import_area (PGconn *conn, const area_t *a, int32_t *area_id, bool *unchanged,
                    char *err, size_t err_len);

/* Opens an import's transaction on the area stored under name: its id in
 * *area_id, and its row lock held until db_import_commit or
 * db_import_rollback. On -1 the transaction is rolled back. */
int db_import_begin (PGconn *conn, const char *name, int32_t *area_id, char *err,
                     size_t err_len);

/* Commits the import's transaction. 0 / -1 (then call db_import_rollback). */
int db_import_commit (PGconn *conn, char *err, size_t err_len);

/* Rolls the import's transaction back when one is open; safe after any
 * failure. */
void db_import_rollback (PGconn *conn);

/* Inside db_import_begin's transaction on area_id: replaces the area's
 * sewer rows (nodes, conduits, pumps) with a's sewer layer (a is the
 * stored area, loaded in the transaction, with its new layer). Borrows a. */
int db_import_replace_sewer (PGconn *conn, int32_t area_id, const area_t *a, char *err,
                             size_t err_len);

/* What db_import_survey stored, as the database counts it. */
typedef struct {
    long points;            /* survey points stored */
    long joined;            /* of them with a feeder (a nearest customer on one) */
    long feeders;           /* distinct feeders joined */
    long outside_patches;   /* points in no weather patch */
    char max_distance_m[32];/* largest point-to-customer distance, "%.1f"; "-" for none */
} db_survey_summary_t;

/* Replaces the survey points of the area stored under area_name with s
 * (lon/lat transformed into the area's SRID when s->geo), in one
 * transaction; each point gets the feeder of its nearest customer point.
 * source names the file in resil.survey_points.source. *sum gets the
 * counts. Borrows everything. */
int db_import_survey (PGconn *conn, const char *area_name, const survey_t *s,
                      const char *source, db_survey_summary_t *sum, char *err, size_t err_len);

/* How many survey points the area stored under area_name has (0 when no
 * such area is stored). Reads only. */
int db_survey_count (PGconn *conn, const char *area_name, long *n, char *err, size_t err_len);

/* Inside a transaction the caller opened that holds the area's lock (as
 * db_store_study's area step does): stores s as the survey points of the
 * area with id area_id (decimal text) when it has none, each joined to the
 * feeder of its nearest customer point, and leaves points already there as
 * they are, so that a survey someone imported is never overwritten. *sum
 * gets the counts of what was stored (all 0 when nothing was). Borrows
 * everything. 0 / -1; the caller rolls back on -1. */
int db_put_survey_if_none (PGconn *conn, const char *area_id, const survey_t *s,
                           const char *source, db_survey_summary_t *sum, char *err,
                           size_t err_len);

/* Writes one line per curated event of the area stored under area_name,
 * in event order: "event: NAME start=ISO hours=N peak=.. duration=.. auc=..
 * weather=yes|no (run resil import weather)". Reads only. */
int db_import_print_curated (PGconn *conn, const char *area_name, FILE *out, char *err,
                             size_t err_len);

#endif
