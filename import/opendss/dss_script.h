/*
 * dss_script.h - reading an OpenDSS circuit's scripts and coordinate files
 * into the importer's circuit model (dss_model.h), one command at a time.
 */
#ifndef RESIL_DSS_SCRIPT_H
#define RESIL_DSS_SCRIPT_H

#include "dss_model.h"
#include "dss_parse.h"

#include <stddef.h>

/* Applies one command read by rd to the model; Redirect and Compile push
 * their file onto rd. 0, or -1 with "file:line: reason" in err. Counts
 * and warnings go to the model's report. */
int dss_script_command (dss_model_t *m, dss_reader_t *rd, const dss_cmd_t *cmd, char *err,
                        size_t err_len);

/* Reads one coordinate file (rows "bus, x, y" split as OpenDSS splits
 * tokens; a first row whose x and y are not numbers taken as a header) into
 * the model's buses. from_srid 0: the values are in Buscoords units (scaled
 * by coord_unit_m later); else they are in EPSG:from_srid and are
 * transformed into the area's SRID. lat_first: rows are "bus, latitude,
 * longitude" (LatLongCoords). 0, or -1 with "file:line: reason" in err. */
int dss_script_read_coords (dss_model_t *m, const char *path, int32_t from_srid, int lat_first,
                            char *err, size_t err_len);

#endif
