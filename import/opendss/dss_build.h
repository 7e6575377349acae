/*
 * dss_build.h - the second phase of the OpenDSS import: from the circuit
 * model read from the scripts (dss_model.h) to a radial study area rooted
 * at the circuit's source bus, with the names of its nodes, edges and
 * customers.
 */
#ifndef RESIL_DSS_BUILD_H
#define RESIL_DSS_BUILD_H

#include "area.h"
#include "dss_model.h"
#include "opendss_names.h"

#include <stddef.h>

/* Builds the area of model m, filling m's report (counts, warnings) and,
 * when names_p is not NULL, *names_p (caller owns it,
 * opendss_names_destroy). master names the circuit in messages. Returns the
 * area (caller owns it, area_destroy) or NULL with a message in err; the
 * model is left as it was apart from bus coordinates inherited across
 * switches and transformers, open states from SwtControl, and the
 * referenced flags, and the caller still frees it. */
area_t *dss_build (dss_model_t *m, const char *master, opendss_names_t **names_p, char *err,
                   size_t err_len);

#endif
