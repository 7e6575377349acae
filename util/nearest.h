/*
 * nearest.h - exact nearest-point queries over a changing subset of a fixed
 * point set: the repair sites of one episode, for the proximity and
 * criticality policies of restore.c, and (every point present, none ever
 * removed) the power buses a SWMM import ties its pumps to (swmm.c).
 *
 * A uniform grid over the points' bounding box (about two points a cell)
 * whose cells hold the present points; a query searches square rings of
 * cells outward from the query's cell and stops only when every unvisited
 * cell is farther than the best point found by a safety margin far above
 * rounding error, so the answer is exactly the minimum of (dx*dx + dy*dy,
 * id) over the present points, the same expression and order the plain scan
 * uses (ties by the lowest id).
 */
#ifndef RESIL_NEAREST_H
#define RESIL_NEAREST_H

#include <stdint.h>

#define NEAREST_NONE UINT32_MAX

typedef struct nearest_t nearest_t;

/* Allocates an empty, reusable index. Returns NULL on allocation failure.
 * Caller owns the result. */
nearest_t *nearest_new (void);
void nearest_destroy (nearest_t **self_p);

/* Lays the grid over points 0..n-1 at (x[i], y[i]), with tie-break ids
 * id[i] (id may be NULL: then a point's id is its index i); none is present
 * afterwards. The arrays are borrowed until the next reset and must not
 * change meanwhile. Returns 0, or -1 on allocation failure (coordinates
 * must be finite). */
int nearest_reset (nearest_t *self, uint32_t n, const double *x, const double *y,
                   const uint32_t *id);

/* Makes point i present (it must be absent) / absent (it must be present). O(1). */
void nearest_insert (nearest_t *self, uint32_t i);
void nearest_remove (nearest_t *self, uint32_t i);

/* Makes every point present, for a static point set. O(cells). */
void nearest_insert_all (nearest_t *self);

/* The present point minimising (dx*dx + dy*dy, id) with dx = x[i] - px,
 * dy = y[i] - py, or NEAREST_NONE when none is present. */
uint32_t nearest_query (const nearest_t *self, double px, double py);

#endif
