/*
 * crs.c - coordinates between two EPSG systems through PROJ (crs.h).
 */
#include "crs.h"
#include "errmsg.h"

#include <math.h>
#include <proj.h>
#include <stdio.h>
#include <stdlib.h>

struct crs_t {
    PJ_CONTEXT *ctx;
    PJ *pj; /* EPSG:from -> EPSG:to, x/y (lon/lat) order */
};

void crs_close (crs_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    crs_t *x = *self_p;
    if (x->pj)
        proj_destroy (x->pj);
    if (x->ctx)
        proj_context_destroy (x->ctx);
    free (x);
    *self_p = NULL;
}

crs_t *crs_open (int32_t from, int32_t to, char *err, size_t err_len)
{
    crs_t *x = calloc (1, sizeof *x);
    if (!x || !(x->ctx = proj_context_create ())) {
        err_set (err, err_len, "PROJ: cannot create a context");
        crs_close (&x);
        return NULL;
    }
    /* Errors are reported through err; PROJ's own log would only repeat them. */
    proj_log_level (x->ctx, PJ_LOG_NONE);
    char source[32], target[32];
    snprintf (source, sizeof source, "EPSG:%d", (int) from);
    snprintf (target, sizeof target, "EPSG:%d", (int) to);
    PJ *raw = proj_create_crs_to_crs (x->ctx, source, target, NULL);
    if (raw) {
        x->pj = proj_normalize_for_visualization (x->ctx, raw);
        proj_destroy (raw);
    }
    if (!x->pj) {
        err_set (err, err_len, "PROJ: no transformation from %s to %s: %s", source, target,
                 proj_context_errno_string (x->ctx, proj_context_errno (x->ctx)));
        crs_close (&x);
        return NULL;
    }
    return x;
}

static bool s_trans (const crs_t *x, PJ_DIRECTION dir, double a, double b, double *oa,
                     double *ob)
{
    PJ_COORD c = proj_trans (x->pj, dir, proj_coord (a, b, 0, 0));
    if (!isfinite (c.xy.x) || !isfinite (c.xy.y) || c.xy.x == HUGE_VAL)
        return false;
    *oa = c.xy.x;
    *ob = c.xy.y;
    return true;
}

bool crs_fwd (const crs_t *self, double x, double y, double *ox, double *oy)
{
    return s_trans (self, PJ_FWD, x, y, ox, oy);
}

bool crs_inv (const crs_t *self, double x, double y, double *ox, double *oy)
{
    return s_trans (self, PJ_INV, x, y, ox, oy);
}
