/*
 * report.h - the summary table `resil run` and `resil report` print on
 * stdout, read back from the resil.* summary tables of a finalized study.
 *
 * The text is deterministic: fixed number formats, rows ordered by
 * event_idx then config_idx then metric, column widths derived only from
 * the stored names, so two runs of the same study print the same bytes.
 */
#ifndef RESIL_REPORT_H
#define RESIL_REPORT_H

#include <libpq-fe.h>
#include <stddef.h>
#include <stdio.h>

/* Prints, for the stored study: per event and configuration the mean and
 * p05-p95 of peak, duration and AUC with the ratio to observed and the
 * strict / pragmatic hits; then hit counts per configuration, the
 * stabilisation points, the sensitivity table when the study swept F, and
 * for each coupled (event, configuration) the flood decile table and the
 * overall flood rates, and the survey comparison when the area has survey
 * points. Before them: the paired differences against the baseline and,
 * for a study that stops adaptively, each cell's episodes and reason.
 * The connection and out are borrowed. Returns 0, or -1 with the reason in
 * err (study not stored or not finalized, query failure, write failure). */
int report_summary (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len);

#endif
