/*
 * compile.h - everything a broker needs from a resolved study: the study
 * area built from its source and every event with its gusts on that area's
 * patches and its observed trajectory.
 *
 * The one place where a study's area source and event names meet the
 * generators (synth.h, storms.h, truth.h) or the database an importer
 * filled (db_area.h, catalogue.h).
 */
#ifndef RESIL_COMPILE_H
#define RESIL_COMPILE_H

#include "area.h"
#include "study.h"
#include <libpq-fe.h>
#include <stddef.h>
#include <stdint.h>

/* Builds the area from study->area_source and resolves
 * study->event_names into events on that area's patches.
 *
 *   - generator "synthetic": the area from its preset and seed; the single
 *     name "all" means every bundled storm in catalogue order; each event
 *     gets its observed trajectory from truth.h. conn is not used (NULL is
 *     fine).
 *   - generator "database": the area stored under area_source.name
 *     (db_load_area) and each event from the area's catalogue
 *     (resil.catalogue_events) with its stored observed series, if any;
 *     "all" means every catalogue event of the area that has weather, by
 *     name. conn is required. An event with no gusts is an error ("event X
 *     on area j1 has no weather: run resil import weather").
 *
 * An unknown or repeated name is an error naming it (and listing the known
 * ones). Deterministic: the same study (and database contents) gives
 * identical outputs.
 *
 * On success returns 0 and the caller owns *area_out (area_destroy) and
 * *events_out, an array of *n_events_out events (event_free on each, then
 * free the array). On error returns -1 with a message in err and leaves the
 * outputs NULL / 0. The connection is borrowed and only read. */
int study_compile (const study_t *study, PGconn *conn, area_t **area_out, event_t **events_out,
                   uint32_t *n_events_out, char *err, size_t err_len);

/* What study_compile returned is freed with study_compiled_free (study.h). */

#endif
