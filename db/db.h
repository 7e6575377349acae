/*
 * db.h - the project's PostgreSQL/PostGIS access (libpq).
 *
 * Conventions: every query uses PQexecParams with $n parameters; bulk rows
 * go through COPY; every function returns 0 on success or -1 with a message
 * in err naming what failed (the SQL step and the server's reason). A
 * function that writes does so in one transaction: on error it rolls back
 * and nothing it was asked to store is half-stored.
 *
 * The connection is owned by the caller and passed in; nothing here keeps
 * global state.
 */
#ifndef RESIL_DB_H
#define RESIL_DB_H

#include "area.h"
#include "study.h"
#include <libpq-fe.h>
#include <stddef.h>
#include <stdint.h>

/* Connects with a libpq conninfo string or URL (NULL or "" means libpq's
 * defaults and the PG* environment variables), giving up after 10 s unless
 * the conninfo's connect_timeout or PGCONNECT_TIMEOUT says otherwise. Returns NULL with the
 * server's reason in err when the database is unreachable. Caller owns the
 * connection (PQfinish). */
PGconn *db_connect (const char *conninfo, char *err, size_t err_len);

/* Applies every schemas/NNN_*.sql migration not yet recorded in
 * resil.schema_migrations (by its version NNN), in order, each in its own
 * transaction, under an advisory lock so that broker and collector starting
 * together are safe. The migrations are compiled into the program when it
 * is built (db/embed_schemas.cmake), so an installed program needs no
 * schemas folder: its database gets the schema of the source it was built
 * from. */
int db_migrate (PGconn *conn, char *err, size_t err_len);

/* db_migrate, also telling how many migrations it applied now and the
 * schema's version after (the highest built in) when given. A database
 * already up to date is only read, so the writer and analyst logins
 * (schemas/011_roles.sql) may call it; when one is not and the login does
 * not own schema resil, err says who may apply it (resil migrate). */
int db_migrate_report (PGconn *conn, int *n_applied, int *version, char *err, size_t err_len);

/* Stores the resolved study (resil.studies, resil.configs), its events
 * (resil.events, resil.event_gusts, observed trajectories) and its area
 * (resil.areas, nodes, components, customers, patches, depots as PostGIS
 * geometries in area->srid) in one transaction. Idempotent: a study id or
 * area already stored is left as it is (the area is keyed by its name).
 * When the study's area is a synthetic one (generator "synthetic", named as
 * synth_area names it) and has no survey points, the synthetic survey of
 * its households after the bundled storms (synth_survey.h) is stored as
 * its resil.survey_points in the same transaction, so the external
 * comparison runs on it; points already there (an import) are kept. */
int db_store_study (PGconn *conn, const study_t *study, const area_t *area,
                    const event_t *events, uint32_t n_events,
                    char *err, size_t err_len);

/* Called for each run of consecutive stored episodes first..last
 * (inclusive) of one (event, config); returns 0 to go on, else the
 * reading stops with that error (the callback writes err). */
typedef int (*db_episode_run_fn) (void *arg, uint32_t event, uint32_t config, uint32_t first,
                                  uint32_t last, char *err, size_t err_len);

/* Which episodes of a study are stored, as maximal runs of consecutive
 * episodes, handed to fn in (event, config, first) order. The server sends
 * them as one 64-bit word per 64 episodes, streamed a row at a time, so
 * memory stays flat however many episodes are stored; this is how a
 * restarted broker plans only the missing units of a 10^7-episode study.
 * In its own transaction when none is open. 0 / -1. */
int db_stored_episode_runs (PGconn *conn, const char *study_id, db_episode_run_fn fn,
                            void *arg, char *err, size_t err_len);

/* The peak, duration and AUC of the first n episodes (episode < n, in
 * episode order) of (event, config) of a stored study, into vals[0..2]
 * (room for n each); *got is how many are stored. 0 / -1. */
int db_first_episodes (PGconn *conn, const char *study_id, uint32_t event, uint32_t config,
                       uint32_t n, double *vals[3], uint32_t *got, char *err, size_t err_len);

/* ---- Collector additions --------------------------------------------- */

#include "resil.pb-c.h"

/* Stores the episodes of a batch of unit results in one transaction: COPY
 * into a session temp staging table, then INSERT ... ON CONFLICT DO NOTHING
 * into resil.episodes, so a unit reissued by the broker and stored twice is
 * harmless (its first copy stays). Bad values (a non-finite metric, a count
 * beyond integer range, an empty study id) are refused before anything is
 * sent. *n_new (may be NULL) gets the number of episode rows actually
 * inserted. The units are borrowed. On -1 the caller can tell a lost
 * connection (PQstatus (conn) == CONNECTION_BAD: retry later) from a
 * refused batch (the data: do not retry as is). */
int db_store_units (PGconn *conn, const Resil__UnitResult *const *units, size_t n_units,
                    uint64_t *n_new, char *err, size_t err_len);

/* The checks db_store_units makes before it sends anything, on their own
 * (no database): every unit has a study id, every index and count fits the
 * database's integers, every metric is finite. 0, or -1 naming the unit. */
int db_units_check (const Resil__UnitResult *const *units, size_t n_units, char *err,
                    size_t err_len);

/* Computes every summary of a study from its stored episodes with stats.c
 * (resil.summaries, hit_counts, ladders, stabilisation, sensitivity,
 * sensitivity_monotone) and replaces the study's rows in those tables in one
 * transaction, so rerunning it gives identical rows. The ladder tolerance is
 * resil.studies.spec->'ladder_tolerance', else 0.05. Fails when the study is
 * not stored. */
int db_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len);

/* ---- Flood ------------------------------------------------------------ */
/* Coupled power-flooding results (db_flood.c, schemas/003_flood.sql). The
 * store and finalize parts run inside the caller's open transaction
 * (db_store_units and db_finalize call them) and neither commits nor rolls
 * back; on -1 the caller rolls back. */

/* Checks the flood fields of every episode with has_flood before anything
 * is sent: finite, non-negative metrics; flooded customer ids strictly
 * ascending and in integer range; a footprint present whenever the flooded
 * area is positive; footprint WKB a well-formed 2D Polygon or MultiPolygon
 * (closed rings of >= 4 finite points, no trailing bytes). 0 / -1. */
int db_flood_check_units (const Resil__UnitResult *const *units, size_t n_units,
                          char *err, size_t err_len);

/* Stores the flood rows of the units' coupled episodes: resil.flood_episodes
 * for each, resil.flood_footprints for each with a footprint (in the study
 * area's SRID; an invalid polygon is repaired with ST_MakeValid and marked
 * `repaired`, with a logged warning). Rows already stored are kept as they
 * are (ON CONFLICT DO NOTHING), like their episodes. A flooded customer id
 * that is not a customer of the study area refuses the batch. The units
 * must have passed db_flood_check_units. 0 / -1. */
int db_flood_store_units (PGconn *conn, const Resil__UnitResult *const *units,
                          size_t n_units, char *err, size_t err_len);

/* Replaces the study's resil.flood_deciles, flood_overall, flood_frequency
 * and the pooled (all events per configuration) flood_deciles_pooled and
 * flood_overall_pooled from its stored coupled episodes (MODEL.md 8). A study
 * without coupled episodes gets no rows. 0 / -1. */
int db_flood_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len);

/* ---- Parameter uncertainty ------------------------------------------ */
/* The values episodes drew for their configurations' uncertain fields
 * (db_params.c, schemas/014_episode_params.sql): stored by db_store_units
 * with their episodes, in its transaction. */

/* Checks the drawn values of every episode before anything is sent: as
 * many fields as values, each field one a distribution may be on
 * (params.h) and given once, each value finite and >= 0. 0 / -1. */
int db_params_check_units (const Resil__UnitResult *const *units, size_t n_units,
                           char *err, size_t err_len);

/* Stores the units' drawn values in resil.episode_params through a staging
 * table, rows already stored kept as they are (ON CONFLICT DO NOTHING), like
 * their episodes, which must be stored first in the same transaction.
 * 0 / -1. */
int db_params_store_units (PGconn *conn, const Resil__UnitResult *const *units,
                           size_t n_units, char *err, size_t err_len);

/* ---- Areas on their own (importers) --------------------------------- */

/* Stores an area as db_store_study does (resil.areas and every area table,
 * sewer layer included), keyed by its name: an area already stored under
 * that name is left as it is (its sewer rows are added when it has none and
 * area has a sewer layer). *area_id (may be NULL) gets its resil.areas id.
 * When conn is idle this is one transaction of its own (BEGIN..COMMIT,
 * rolled back on error); when conn is already inside a transaction it runs
 * in it and leaves COMMIT / ROLLBACK to the caller, so that an importer can
 * make a larger change atomic. Borrows everything. 0 / -1. */
int db_store_area (PGconn *conn, const area_t *area, int32_t *area_id, char *err,
                   size_t err_len);

#endif
