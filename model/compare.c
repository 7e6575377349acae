/*
 * compare.c - correlation statistics of the survey comparison (compare.h).
 *
 * Two passes (weighted means, then centred sums) rather than the one-pass
 * sum-of-products formula: survey rates near 0.5 against outage hours in
 * the tens would otherwise lose digits to cancellation.
 */
#include "compare.h"
#include "errmsg.h"

#include <math.h>
#include <stdlib.h>

int compare_pearson (const double *x, const double *y, const double *w, size_t n,
                     double *r, char *err, size_t err_len)
{
    *r = NAN;
    double sw = 0.0, sx = 0.0, sy = 0.0;
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        if (!isfinite (x[i]) || !isfinite (y[i]))
            return err_fail (err, err_len, "pearson: point %zu is not finite (%g, %g)", i, x[i],
                             y[i]);
        if (!isfinite (wi) || wi < 0.0)
            return err_fail (err, err_len, "pearson: weight %zu must be finite and >= 0, got %g",
                             i, wi);
        if (wi > 0.0) {
            sw += wi;
            sx += wi * x[i];
            sy += wi * y[i];
            m++;
        }
    }
    if (m < 2)
        return 0;
    double mx = sx / sw, my = sy / sw;
    double cxy = 0.0, cxx = 0.0, cyy = 0.0;
    for (size_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        if (wi == 0.0)
            continue;
        double dx = x[i] - mx, dy = y[i] - my;
        cxy += wi * dx * dy;
        cxx += wi * dx * dx;
        cyy += wi * dy * dy;
    }
    if (!(cxx > 0.0) || !(cyy > 0.0))
        return 0;
    double v = cxy / sqrt (cxx * cyy);
    /* Rounding can push a perfect correlation a hair past 1. */
    *r = v > 1.0 ? 1.0 : v < -1.0 ? -1.0 : v;
    return 0;
}

typedef struct {
    double v;
    size_t i;
} keyed_t;

static int s_cmp_keyed (const void *a, const void *b)
{
    const keyed_t *p = a, *q = b;
    if (p->v != q->v)
        return p->v < q->v ? -1 : 1;
    return (p->i > q->i) - (p->i < q->i);
}

int compare_ranks (const double *x, size_t n, double *rank, char *err, size_t err_len)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite (x[i]))
            return err_fail (err, err_len, "ranks: value %zu is not finite (%g)", i, x[i]);
    if (n == 0)
        return 0;
    keyed_t *k = malloc (n * sizeof *k);
    if (!k)
        return err_fail (err, err_len, "ranks: out of memory for %zu values", n);
    for (size_t i = 0; i < n; i++)
        k[i] = (keyed_t) {x[i], i};
    qsort (k, n, sizeof *k, s_cmp_keyed);
    for (size_t a = 0; a < n;) {
        size_t b = a + 1;
        while (b < n && k[b].v == k[a].v)
            b++;
        /* Positions a..b-1 hold ranks a+1..b; each gets their mean. */
        double avg = 0.5 * ((double) (a + 1) + (double) b);
        for (size_t j = a; j < b; j++)
            rank[k[j].i] = avg;
        a = b;
    }
    free (k);
    return 0;
}

int compare_spearman (const double *x, const double *y, size_t n, double *rho,
                      char *err, size_t err_len)
{
    *rho = NAN;
    if (n < 2) {
        /* Still refuse non-finite input, so a bad value never hides. */
        for (size_t i = 0; i < n; i++)
            if (!isfinite (x[i]) || !isfinite (y[i]))
                return err_fail (err, err_len, "spearman: point %zu is not finite", i);
        return 0;
    }
    double *rx = malloc (n * sizeof *rx), *ry = malloc (n * sizeof *ry);
    int rc = -1;
    if (!rx || !ry)
        err_set (err, err_len, "spearman: out of memory for %zu points", n);
    else if (compare_ranks (x, n, rx, err, err_len) == 0
             && compare_ranks (y, n, ry, err, err_len) == 0)
        rc = compare_pearson (rx, ry, NULL, n, rho, err, err_len);
    free (rx);
    free (ry);
    return rc;
}
