/*
 * compare.h - the statistics of the external survey comparison (MODEL.md
 * section 8): weighted and plain Pearson correlation and Spearman's rank
 * correlation with average ranks for ties.
 *
 * Pure functions over caller-owned arrays; nothing is kept. A coefficient
 * that is undefined (fewer than two points, or a variable that does not
 * vary) is NAN, not an error: a study area whose survey touches one feeder
 * is a legitimate, if uninformative, comparison. Bad input (a non-finite
 * value, a negative weight) is an error, 0 / -1 with a message in err.
 */
#ifndef RESIL_COMPARE_H
#define RESIL_COMPARE_H

#include <stddef.h>

/* Pearson correlation of x and y, weighted by w (NULL: every weight 1):
 *   r = sum w (x - mx)(y - my) / sqrt (sum w (x - mx)^2 * sum w (y - my)^2)
 * with mx, my the weighted means. Points of weight 0 do not count. *r gets
 * the coefficient, or NAN when fewer than two points have positive weight
 * or either variable is constant over them. Borrows the arrays. 0 / -1. */
int compare_pearson (const double *x, const double *y, const double *w, size_t n,
                     double *r, char *err, size_t err_len);

/* Ranks 1..n of x in ascending order, ties sharing the average of the
 * ranks they span (1, 2.5, 2.5, 4). rank has n slots, owned by the caller.
 * 0, or -1 on a non-finite value or out of memory. */
int compare_ranks (const double *x, size_t n, double *rank, char *err, size_t err_len);

/* Spearman's rho: the Pearson correlation of the average ranks of x and of
 * y; NAN when it is undefined (n < 2, or either variable constant). 0 / -1. */
int compare_spearman (const double *x, const double *y, size_t n, double *rho,
                      char *err, size_t err_len);

#endif
