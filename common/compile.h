/*
 * compile.h - everything a broker needs from a resolved study: the study
 * area built from its source and every event with its gusts on that area's
 * patches and its observed trajectory.
 *
 * The one place where a study's area source and event names meet the
 * generators (synth.h, storms.h, truth.h); importers of real data plug in
 * here later as further generators.
 */
#ifndef RESIL_COMPILE_H
#define RESIL_COMPILE_H

#include "area.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

/* Builds the area from study->area_source (generator "synthetic" with its
 * preset and seed; any other generator is an error naming it) and resolves
 * study->event_names: the single name "all" means every bundled storm in
 * catalogue order; an unknown or repeated name is an error naming it (and
 * listing the known ones). Each event gets its gusts on the area's patches
 * and its observed trajectory (truth.h). Deterministic: the same study
 * gives identical outputs.
 *
 * On success returns 0 and the caller owns *area_out (area_destroy) and
 * *events_out, an array of *n_events_out events (event_free on each, then
 * free the array). On error returns -1 with a message in err and leaves the
 * outputs NULL / 0. */
int study_compile (const study_t *study, area_t **area_out, event_t **events_out,
                   uint32_t *n_events_out, char *err, size_t err_len);

/* Frees what study_compile returned (any of them may be NULL) and resets
 * the pointers. */
void study_compiled_free (area_t **area, event_t **events, uint32_t *n_events);

#endif
