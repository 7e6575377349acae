/*
 * dist.h - the distributions a configuration field may follow under
 * parameter uncertainty (dist_t in study.h): uniform, triangular and
 * lognormal.
 *
 * Every distribution is sampled by inverting its CDF at one uniform draw
 * (dist_quantile). One draw per field and episode therefore gives a value
 * whatever the distribution, and two distributions on the same field, fed
 * the same draw, give values in the same rank: configurations that differ
 * in a distribution are compared on coupled draws (common random numbers).
 *
 * Every function is pure: no state, no allocation.
 */
#ifndef RESIL_DIST_H
#define RESIL_DIST_H

#include "rng.h"
#include "study.h"
#include <stddef.h>

/* "uniform", "triangular", "lognormal"; NULL for DIST_NONE or a bad kind. */
const char *dist_name (int kind);
/* The kind named, or -1. */
int dist_from_name (const char *name);
/* Number of parameters of a kind (2 or 3; 0 for a bad kind). */
int dist_n_params (int kind);
/* Name of parameter i of a kind as the spec writes it ("min", "mode",
 * "max", "median", "sigma"); NULL when out of range. */
const char *dist_param_name (int kind, int i);

/* Checks a distribution: a known kind, finite parameters, min <= max,
 * min <= mode <= max, median > 0, sigma >= 0. Returns 0, or -1 with the
 * reason in err ("sigma must be >= 0, got -0.1"). Degenerate ones (min =
 * max, sigma = 0) are valid: they always give the same value. */
int dist_check (const dist_t *d, char *err, size_t err_len);

/* Standard normal quantile, Phi^-1(u) for 0 < u < 1 (Wichura's AS 241,
 * relative error about 1e-16). */
double dist_normal_quantile (double u);

/* The value of d at probability u, 0 < u < 1 (d must pass dist_check;
 * u is kept within [2^-54, 1 - 2^-53], the range of rng_uniform's draws).
 * Non-decreasing in u; within [min, max] for the bounded kinds. */
double dist_quantile (const dist_t *d, double u);

/* One draw: dist_quantile at one rng_uniform draw of r. */
double dist_sample (const dist_t *d, rng_t *r);

/* The median, dist_quantile (d, 0.5) computed in closed form. */
double dist_median (const dist_t *d);

/* The least and the greatest value dist_sample can return: min and max
 * for the bounded kinds; for the lognormal the quantiles at the extreme
 * probabilities a draw is taken at (2^-54 and 1 - 2^-53, dist.c), median x
 * exp (-8.29 sigma) and median x exp (8.21 sigma). */
void dist_extremes (const dist_t *d, double *lo, double *hi);

#endif
