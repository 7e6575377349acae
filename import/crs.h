/*
 * crs.h - coordinates from one coordinate reference system to another
 * (EPSG:from to EPSG:to) through PROJ, in x/y (lon/lat) axis order whatever
 * the systems' own order. The weather importer maps lon/lat grid cells onto
 * an area with it, the OpenDSS importer coordinates given in another CRS
 * (LatLongCoords, --coords-srid).
 *
 * A crs_t owns its PROJ context and is used by one thread at a time.
 */
#ifndef RESIL_CRS_H
#define RESIL_CRS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct crs_t crs_t;

/* A transformation from EPSG:from to EPSG:to; NULL with a message in err
 * when PROJ has none. Caller owns it (crs_close). */
crs_t *crs_open (int32_t from, int32_t to, char *err, size_t err_len);

/* Frees the transformation and sets *self_p to NULL. Safe on NULL. */
void crs_close (crs_t **self_p);

/* A point from the first system to the second; false when it has no image
 * (outside the systems' area of use, not finite). */
bool crs_fwd (const crs_t *self, double x, double y, double *ox, double *oy);

/* The inverse, from the second system to the first. */
bool crs_inv (const crs_t *self, double x, double y, double *ox, double *oy);

#endif
