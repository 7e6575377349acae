/*
 * metrics.h - episode metrics from the exact customers-out step function
 * (MODEL.md sections 5 and 6).
 *
 * The step function is a list of change points (t, out): from time t on,
 * `out` customers are out, until the next point. Before the first point
 * nothing is out. Several points may share a time; the last one at a time
 * is the value from that time on (the others last zero time and count for
 * nothing, not even for the peak).
 */
#ifndef RESIL_METRICS_H
#define RESIL_METRICS_H

#include "engine.h"
#include <stddef.h>
#include <stdint.h>

typedef struct {
    double t;     /* hours from the start of hour 0 of the weather window */
    uint64_t out; /* customers out from t on */
} step_t;

/* Fills peak, duration, auc and the hourly trajectory of *out (growing its
 * buffer; n_failed is left alone) from n change points in non-decreasing
 * time order.
 *   peak     = max customers out;
 *   duration = time of the last return to 0 out minus the first time out > 0
 *              (0 when no customer was ever out);
 *   auc      = exact integral of the step function, customer-hours;
 *   traj[m]  = customers out at hour mark m (points at times <= m count),
 *              m = 0 .. ceil(last return to 0); just [0] when no customer
 *              was ever out.
 * Returns -1 with a message in err when the points are out of order, the
 * function does not end at 0 out, a count exceeds 2^32-1 (trajectory
 * values are 32-bit), or on allocation failure. */
int metrics_compute (const step_t *steps, size_t n, episode_result_t *out,
                     char *err, size_t err_len);

#endif
