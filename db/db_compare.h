/*
 * db_compare.h - the database side of the external survey comparison
 * (MODEL.md section 8; schemas/006_survey.sql): per-feeder customer-hours
 * of each episode folded into per (event, configuration, feeder) sums as
 * units are stored, and at finalize the per-feeder vulnerability, the
 * survey-to-feeder table and its correlation statistics.
 *
 * Like the flood module (db.h, "Flood"), the store and finalize functions
 * run inside a transaction their caller opened and neither commits nor
 * rolls back; on -1 the caller rolls back. Order inside that transaction:
 *   db_store_units: check_units before BEGIN, store_units with the rows
 *     the episode insert returned (the episodes it really added);
 *   db_finalize: db_compare_finalize after db_flood_finalize (the flood
 *     probability per customer reads resil.flood_frequency).
 */
#ifndef RESIL_DB_COMPARE_H
#define RESIL_DB_COMPARE_H

#include "resil.pb-c.h"
#include <libpq-fe.h>
#include <stddef.h>
#include <stdio.h>

/* Checks the per-feeder fields of every episode before anything is sent:
 * feeder_ids and feeder_cust_hours of equal length, ids strictly ascending
 * and in integer range, values finite and positive, and their sum equal to
 * the episode's auc (relative 1e-6: they are two sums of the same step
 * function). Borrows the units. 0 / -1 naming the unit and episode. */
int db_compare_check_units (const Resil__UnitResult *const *units, size_t n_units,
                            char *err, size_t err_len);

/* Adds the per-feeder customer-hours of the units' episodes that the
 * batch's episode insert really added (inserted: its RETURNING rows
 * study_id, event_idx, config_idx, episode; NULL when every episode of the
 * units was added, each once) into resil.feeder_hours, so
 * each episode is added at most once ever: a reissued unit, or one stored
 * by another collector, adds nothing. Borrows units and inserted. The
 * units must have passed db_compare_check_units. 0 / -1. */
int db_compare_store_units (PGconn *conn, const Resil__UnitResult *const *units,
                            size_t n_units, const PGresult *inserted, char *err,
                            size_t err_len);

/* Replaces the study's resil.feeder_vulnerability from the folded sums and,
 * when the study's area has survey points, its resil.survey_feeders and
 * resil.survey_comparison: per configuration and kind ('outage': mean
 * outage hours per customer; 'flood', coupled configurations only: flood
 * probability per customer), over all the study's events, each survey
 * point counting on the feeder of its nearest customer; weighted Pearson
 * (weights = points per feeder), Pearson, Spearman and coverage = points on
 * a compared feeder / points of the area. Rerunning it gives identical
 * rows. Fails when the study is not stored. 0 / -1. */
int db_compare_finalize (PGconn *conn, const char *study_id, char *err, size_t err_len);

/* Prints the study's resil.survey_comparison rows (after report.h's
 * summary table in `resil run` and `resil report`): a blank line, a title
 * line and one line per configuration and kind (outage first), the
 * statistics to three decimals and "-" where undefined. Prints nothing
 * when the study has no rows (its area has no survey points), so the
 * output of a study without a survey is unchanged. Deterministic, like
 * report.h. Borrows conn and out. 0 / -1 (query or write failure). */
int db_compare_print (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len);

#endif
