/*
 * db_int.h - private parts shared by the database modules, which are all of
 * db/: every .c file there uses it (db_util.c implements it), from db.c and
 * db_finalize.c to catalogue.c, outages.c and report.c. It holds the COPY
 * appends for the text buffer (sbuf.h), query helpers that name the failing
 * step, and COPY in text and binary format with every libpq call checked. It sits in
 * db/internal/, which only the db library sees: nothing outside db/
 * includes it; the library's public faces are db.h, db_area.h,
 * db_compare.h, catalogue.h, report.h and outages.h.
 *
 * Every helper that can fail returns 0 / -1 (or NULL) with a one-line
 * message "<step>: <server's reason>" in the caller's err buffer, written
 * with errmsg.h.
 */
#ifndef RESIL_DB_INT_H
#define RESIL_DB_INT_H

#include "area.h"
#include "resil.pb-c.h"

#include "sbuf.h"

#include <libpq-fe.h>
#include <stddef.h>
#include <stdint.h>

/* Advisory lock keys ("resl" in ASCII): migrations take the session lock
 * (DB_LOCK_CLASS, DB_LOCK_MIGRATE); storing an area or a study takes
 * transaction locks in the same class, keyed by the hash of its name. */
#define DB_LOCK_CLASS 1919251308
#define DB_LOCK_MIGRATE 1

/* ---- Text buffer: COPY-specific appends (the buffer is sbuf.h) -------- */

/* Appends s escaped for a COPY text-format field (backslash, tab, line
 * ends). */
void sbuf_copy_text (sbuf_t *b, const char *s);

/* Appends a double as COPY text: %.17g round-trips exactly; NAN is NULL. */
void sbuf_double (sbuf_t *b, double v);

/* Appends v as a PostgreSQL array literal: {1,2,3}. */
void sbuf_uint_array (sbuf_t *b, const uint32_t *v, size_t n);

/* "t" or "f", a boolean as COPY text and as a text parameter. */
const char *db_bool_text (int b);

/* ---- Parameter uncertainty (db_params.c) ------------------------------ */

/* Checks that every episode of the units draws exactly its configuration's
 * uncertain fields. keys holds one row per (study, event, config) of the
 * batch whose configuration has distributions: study, event, config in
 * columns 0-2 and the fields' paths, sorted and comma-separated, in
 * column 5 (db_units.c asks for it with the batch's key check); a unit not
 * in it must draw nothing. 0 / -1 naming the first episode that does not. */
int db_params_check_configs (const Resil__UnitResult *const *units, size_t n_units,
                             const PGresult *keys, char *err, size_t err_len);

/* ---- Queries --------------------------------------------------------- */

/* The server's reason for a failed result (res may be NULL: then the
 * connection's), written to buf on one line: libpq's messages span lines
 * ("...failed: ...\n\tIs the server running...?\n") and a log line must
 * stay one line. Returns buf. */
const char *pq_reason (PGconn *conn, const PGresult *res, char *buf, size_t len);

/* Runs a fixed statement (no parameters; several may be separated by
 * semicolons). 0 / -1 with err naming step. */
int db_exec_cmd (PGconn *conn, const char *sql, const char *step, char *err, size_t err_len);

/* PQexecParams with n text parameters; returns the result when its status
 * is COMMAND_OK or TUPLES_OK, else NULL with err naming step. Caller owns
 * the result (PQclear). */
PGresult *db_exec_params (PGconn *conn, const char *sql, int n, const char *const *vals,
                          const char *step, char *err, size_t err_len);

/* db_exec_params for a statement whose rows are not wanted. 0 / -1. */
int db_exec_params_cmd (PGconn *conn, const char *sql, int n, const char *const *vals,
                        const char *step, char *err, size_t err_len);

/* Rolls back after an error when a transaction is open, and only then; the
 * caller's err keeps the first error message. */
void db_rollback (PGconn *conn);

/* ---- COPY ------------------------------------------------------------ */

/* One COPY ... FROM STDIN in progress: rows are appended to buf (text
 * format) and sent every megabyte, so that a city area never sits in
 * memory twice. step names the COPY in messages and must outlive it. */
typedef struct {
    PGconn *conn;
    const char *step;
    sbuf_t buf;
    int binary;     /* db_copy_begin_binary: the trailer goes out at the end */
} db_copy_t;

/* Starts the COPY statement sql. 0 / -1; on -1 there is nothing to end. */
int db_copy_begin (db_copy_t *c, PGconn *conn, const char *sql, const char *step, char *err,
                   size_t err_len);

/* Call after each row: sends the buffer once it passed the threshold (or
 * reports an allocation failure while building rows). 0 / -1. */
int db_copy_row_done (db_copy_t *c, char *err, size_t err_len);

/* Ends the COPY: with ok == 0 it is aborted (the server then fails it and
 * err keeps the caller's message). Returns 0 only when the server accepted
 * every row. Frees the buffer. */
int db_copy_end (db_copy_t *c, int ok, char *err, size_t err_len);

/* Ends a COPY whose rows were built with status rc: the result is 0 only
 * when both the rows and the server's answer were good. */
int db_copy_close (db_copy_t *c, int rc, char *err, size_t err_len);

/* Sends rows already built in b as the whole of the COPY statement sql.
 * Takes b's text: b is empty afterwards whatever the outcome. A b whose
 * building failed is refused before the COPY starts. 0 / -1. */
int db_copy_buffer (PGconn *conn, const char *sql, sbuf_t *b, const char *step, char *err,
                    size_t err_len);

/* A batch's staging table: creates it when this session has none yet
 * (create_sql: CREATE TEMP TABLE IF NOT EXISTS ... ON COMMIT DELETE ROWS,
 * so later batches cost no catalog change) and fills it with the rows in b
 * through copy_sql (db_copy_buffer: takes b's text). 0 / -1. */
int db_stage_copy (PGconn *conn, const char *create_sql, const char *copy_sql, sbuf_t *b,
                   const char *step, char *err, size_t err_len);

/* ---- COPY in binary format ------------------------------------------ */
/* PostgreSQL's binary COPY (the PGCOPY signature, then per row a field
 * count and length-prefixed fields in network byte order): the server
 * reads integers, floats and geometries without parsing text, which is
 * most of the cost of a text COPY of a city area. Floats travel as their
 * IEEE bits, so a value stored this way is the value a %.17g text COPY
 * stores. Geometries go as EWKB (little-endian, with the SRID), which
 * PostGIS's binary receive function takes as it is. */

/* Starts the COPY statement sql, which must say (FORMAT binary), and puts
 * the file header in c's buffer; rows then go in with the db_bin_* appends
 * and db_copy_row_done, and db_copy_end / db_copy_close send the trailer.
 * 0 / -1; on -1 there is nothing to end. */
int db_copy_begin_binary (db_copy_t *c, PGconn *conn, const char *sql, const char *step,
                          char *err, size_t err_len);

/* A row's field count, then each of its fields in column order. */
void db_bin_row (sbuf_t *b, uint16_t n_fields);
void db_bin_null (sbuf_t *b);
void db_bin_int4 (sbuf_t *b, int32_t v);
void db_bin_int8 (sbuf_t *b, int64_t v);
void db_bin_float4 (sbuf_t *b, float v);
void db_bin_float8 (sbuf_t *b, double v);
void db_bin_bool (sbuf_t *b, int v);
/* A text field: s's bytes, without escaping (binary COPY has none; the
 * server converts from the client encoding and refuses invalid bytes). */
void db_bin_text (sbuf_t *b, const char *s);
/* An integer[] field of n elements, none NULL; each v[i] <= INT32_MAX
 * (the caller checked). */
void db_bin_int4_array (sbuf_t *b, const uint32_t *v, size_t n);

/* Geometry fields as EWKB with srid: a point; a linestring through the n
 * vertices (x[i], y[i]); a polygon whose one ring is the axis-aligned box
 * {xmin, ymin, xmax, ymax}, counter-clockwise from (xmin, ymin) and closed. */
void db_bin_point (sbuf_t *b, int32_t srid, double x, double y);
void db_bin_linestring (sbuf_t *b, int32_t srid, const double *x, const double *y, uint32_t n);
void db_bin_box (sbuf_t *b, int32_t srid, const double box[4]);

/* ---- Areas (db_area_store.c) ----------------------------------------- */

/* Checks every index of the area against its array before any row is
 * built, so that bad input is an error message and never a stray read.
 * 0 / -1. */
int db_area_check (const area_t *a, char *err, size_t err_len);

/* Inside the caller's open transaction: finds the area by name, or stores
 * its resil.areas row and its rows in every area table when it is new.
 * Writes the area's id as text to area_id (id_len >= 24). The area must
 * have passed db_area_check. Borrows a. 0 / -1; on -1 the caller rolls
 * back. */
int db_area_put (PGconn *conn, const area_t *a, char *area_id, size_t id_len, char *err,
                 size_t err_len);

#endif
