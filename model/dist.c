/*
 * dist.c - uniform, triangular and lognormal distributions sampled by
 * inversion (see dist.h).
 */
#include "dist.h"
#include "errmsg.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const struct {
    const char *name;
    int n;
    const char *param[3];
} s_kinds[DIST_COUNT] = {
    [DIST_NONE] = {NULL, 0, {NULL, NULL, NULL}},
    [DIST_UNIFORM] = {"uniform", 2, {"min", "max", NULL}},
    [DIST_TRIANGULAR] = {"triangular", 3, {"min", "mode", "max"}},
    [DIST_LOGNORMAL] = {"lognormal", 2, {"median", "sigma", NULL}},
};

/* The probabilities a draw is taken at are kept within [2^-54, 1 - 2^-53]:
 * rng_uniform's smallest value is 2^-54, and its (k + 0.5) / 2^53 rounds to
 * even in the upper half, so its largest is 1 - 2^-53 except that k =
 * 2^53 - 1 rounds to 1 itself (once in 2^53 draws), where the normal
 * quantile is infinite. */
#define S_U_MIN 0x1.0p-54
#define S_U_MAX (1.0 - 0x1.0p-53)

/* x kept within [lo, hi] against rounding at the ends. */
static double s_clamp (double x, double lo, double hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

const char *dist_name (int kind)
{
    return kind > DIST_NONE && kind < DIST_COUNT ? s_kinds[kind].name : NULL;
}

int dist_from_name (const char *name)
{
    for (int k = DIST_NONE + 1; name && k < DIST_COUNT; k++)
        if (strcmp (name, s_kinds[k].name) == 0)
            return k;
    return -1;
}

int dist_n_params (int kind)
{
    return kind > DIST_NONE && kind < DIST_COUNT ? s_kinds[kind].n : 0;
}

const char *dist_param_name (int kind, int i)
{
    if (i < 0 || i >= dist_n_params (kind))
        return NULL;
    return s_kinds[kind].param[i];
}

int dist_check (const dist_t *d, char *err, size_t err_len)
{
    if (!d || !dist_name ((int) d->kind))
        return err_fail (err, err_len, "unknown distribution kind %d", d ? (int) d->kind : -1);
    int n = dist_n_params ((int) d->kind);
    for (int i = 0; i < n; i++)
        if (!isfinite (d->p[i]))
            return err_fail (err, err_len, "%s must be a finite number, got %g",
                             dist_param_name ((int) d->kind, i), d->p[i]);
    switch (d->kind) {
    case DIST_UNIFORM:
        if (d->p[0] > d->p[1])
            return err_fail (err, err_len, "min %g must not exceed max %g", d->p[0], d->p[1]);
        return 0;
    case DIST_TRIANGULAR:
        if (d->p[0] > d->p[2])
            return err_fail (err, err_len, "min %g must not exceed max %g", d->p[0], d->p[2]);
        if (d->p[1] < d->p[0] || d->p[1] > d->p[2])
            return err_fail (err, err_len, "mode %g must lie between min %g and max %g",
                             d->p[1], d->p[0], d->p[2]);
        return 0;
    case DIST_LOGNORMAL:
        if (!(d->p[0] > 0))
            return err_fail (err, err_len, "median must be a positive number, got %g", d->p[0]);
        if (!(d->p[1] >= 0))
            return err_fail (err, err_len, "sigma must be >= 0, got %g", d->p[1]);
        return 0;
    default:
        return err_fail (err, err_len, "unknown distribution kind %d", (int) d->kind);
    }
}

/*
 * Wichura, M. J. (1988), Algorithm AS 241: The percentage points of the
 * normal distribution, Applied Statistics 37, 477-484 (PPND16): rational
 * approximations in three ranges of u, relative error about 1e-16. The
 * coefficients are the published ones.
 */
double dist_normal_quantile (double u)
{
    double q = u - 0.5;
    if (fabs (q) <= 0.425) {
        double r = 0.180625 - q * q;
        double num = ((((((2509.0809287301226727 * r + 33430.575583588128105) * r
                          + 67265.770927008700853) * r + 45921.953931549871457) * r
                        + 13731.693765509461125) * r + 1971.5909503065514427) * r
                      + 133.14166789178437745) * r + 3.387132872796366608;
        double den = ((((((5226.495278852854561 * r + 28729.085735721942674) * r
                          + 39307.89580009271061) * r + 21213.794301586595867) * r
                        + 5394.1960214247511077) * r + 687.1870074920579083) * r
                      + 42.313330701600911252) * r + 1.0;
        return q * num / den;
    }
    double r = q < 0 ? u : 1.0 - u;
    r = sqrt (-log (r));
    double v;
    if (r <= 5.0) {
        r -= 1.6;
        double num = ((((((7.7454501427834140764e-4 * r + 0.0227238449892691845833) * r
                          + 0.24178072517745061177) * r + 1.27045825245236838258) * r
                        + 3.64784832476320460504) * r + 5.7694972214606914055) * r
                      + 4.6303378461565452959) * r + 1.42343711074968357734;
        double den = ((((((1.05075007164441684324e-9 * r + 5.475938084995344946e-4) * r
                          + 0.0151986665636164571966) * r + 0.14810397642748007459) * r
                        + 0.68976733498510000455) * r + 1.6763848301838038494) * r
                      + 2.05319162663775882187) * r + 1.0;
        v = num / den;
    } else {
        r -= 5.0;
        double num = ((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r
                          + 0.0012426609473880784386) * r + 0.026532189526576123093) * r
                        + 0.29656057182850489123) * r + 1.7848265399172913358) * r
                      + 5.4637849111641143699) * r + 6.6579046435011037772;
        double den = ((((((2.04426310338993978564e-15 * r + 1.4215117583164458887e-7) * r
                          + 1.8463183175100546818e-5) * r + 7.868691311456132591e-4) * r
                        + 0.0148753612908506148525) * r + 0.13692988092273580531) * r
                      + 0.59983220655588793769) * r + 1.0;
        v = num / den;
    }
    return q < 0 ? -v : v;
}

double dist_quantile (const dist_t *d, double u)
{
    u = s_clamp (u, S_U_MIN, S_U_MAX);
    switch (d->kind) {
    case DIST_UNIFORM:
        return s_clamp (d->p[0] + (d->p[1] - d->p[0]) * u, d->p[0], d->p[1]);
    case DIST_TRIANGULAR: {
        double a = d->p[0], c = d->p[1], b = d->p[2];
        if (!(b > a))
            return a;
        /* F(c) = (c - a) / (b - a); the two branches invert the CDF's
         * rising and falling quadratic pieces. */
        double x = u * (b - a) < c - a ? a + sqrt (u * (b - a) * (c - a))
                                       : b - sqrt ((1.0 - u) * (b - a) * (b - c));
        return s_clamp (x, a, b);
    }
    case DIST_LOGNORMAL:
        if (d->p[1] == 0.0)
            return d->p[0];
        return d->p[0] * exp (d->p[1] * dist_normal_quantile (u));
    default:
        return NAN;
    }
}

double dist_sample (const dist_t *d, rng_t *r)
{
    return dist_quantile (d, rng_uniform (r));
}

double dist_median (const dist_t *d)
{
    switch (d->kind) {
    case DIST_UNIFORM:
        return 0.5 * (d->p[0] + d->p[1]);
    case DIST_TRIANGULAR: {
        double a = d->p[0], c = d->p[1], b = d->p[2];
        if (!(b > a))
            return a;
        if (c - a >= 0.5 * (b - a))
            return a + sqrt (0.5 * (b - a) * (c - a));
        return b - sqrt (0.5 * (b - a) * (b - c));
    }
    case DIST_LOGNORMAL:
        return d->p[0];
    default:
        return NAN;
    }
}

void dist_extremes (const dist_t *d, double *lo, double *hi)
{
    switch (d->kind) {
    case DIST_UNIFORM:
        *lo = d->p[0];
        *hi = d->p[1];
        return;
    case DIST_TRIANGULAR:
        *lo = d->p[0];
        *hi = d->p[2];
        return;
    default:
        *lo = dist_quantile (d, S_U_MIN);
        *hi = dist_quantile (d, S_U_MAX);
        return;
    }
}
