/*
 * dss_model.c - the containers of the OpenDSS importer's circuit model
 * (dss_model.h): element tables, buses, the string pool and warnings.
 */
#include "dss_model.h"
#include "vec.h"

#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void dss_model_warn (dss_model_t *m, const char *fmt, ...)
{
    opendss_report_t *r = m->rep;
    if (r->n_warnings < OPENDSS_MAX_WARNINGS) {
        va_list ap;
        va_start (ap, fmt);
        vsnprintf (r->warning[r->n_warnings], sizeof r->warning[0], fmt, ap);
        va_end (ap);
    }
    r->n_warnings++;
}

char *dss_model_keep (dss_model_t *m, const char *s)
{
    if (VEC_RESERVE (m->pool, m->cap_pool, m->n_pool + 1) != 0)
        return NULL;
    char *c = strdup (s);
    if (c)
        m->pool[m->n_pool++] = c;
    return c;
}

uint32_t dss_table_new (dss_table_t *t, const char *key, int *redefined)
{
    uint32_t idx = strmap_get (&t->map, key);
    *redefined = idx != DSS_NONE;
    if (idx == DSS_NONE) {
        if (vec_reserve (&t->items, &t->cap, (size_t) t->n + 1, t->size) != 0)
            return DSS_NONE;
        idx = t->n++;
        if (strmap_put (&t->map, key, idx) != 0)
            return DSS_NONE;
        memset ((char *) t->items + (size_t) idx * t->size, 0, t->size);
    }
    return idx;
}

static void s_tab_free (dss_table_t *t)
{
    free (t->items);
    strmap_free (&t->map);
    size_t size = t->size;
    memset (t, 0, sizeof *t);
    t->size = size;
}

void dss_model_free (dss_model_t *m)
{
    for (size_t i = 0; i < m->n_pool; i++)
        free (m->pool[i]);
    free (m->pool);
    m->pool = NULL;
    m->n_pool = m->cap_pool = 0;
    free (m->bus);
    m->bus = NULL;
    m->n_bus = m->cap_bus = 0;
    strmap_free (&m->bus_map);
    s_tab_free (&m->lines);
    s_tab_free (&m->codes);
    s_tab_free (&m->geoms);
    s_tab_free (&m->xfmrs);
    s_tab_free (&m->xcodes);
    s_tab_free (&m->loads);
    s_tab_free (&m->swts);
    s_tab_free (&m->pds);
    s_tab_free (&m->srcs);
    strmap_free (&m->kept_map);
    crs_close (&m->crs);
    free (m->kept_xy);
    m->kept_xy = NULL;
    m->n_kept = 0;
    m->cap_kept = 0;
    m->has_circuit = 0;
    m->act_cls = DSS_C_NONE;
    m->coords_given = 0;
}

void dss_model_init (dss_model_t *m, const opendss_opts_t *opts, opendss_report_t *rep)
{
    memset (m, 0, sizeof *m);
    m->opts = opts;
    m->rep = rep;
    m->lines.size = sizeof (dss_line_t);
    m->codes.size = sizeof (dss_linecode_t);
    m->geoms.size = sizeof (dss_geometry_t);
    m->xfmrs.size = sizeof (dss_xfmr_t);
    m->xcodes.size = sizeof (dss_xfmr_t);
    m->loads.size = sizeof (dss_load_t);
    m->swts.size = sizeof (dss_swt_t);
    m->pds.size = sizeof (dss_pd_t);
    m->srcs.size = sizeof (dss_src_t);
}

int dss_model_kept_xy (const dss_model_t *m, const char *name, double *x, double *y, int *geo)
{
    uint32_t k = strmap_get (&m->kept_map, name);
    if (k == DSS_NONE)
        return 0;
    *x = m->kept_xy[3 * k];
    *y = m->kept_xy[3 * k + 1];
    *geo = m->kept_xy[3 * k + 2] != 0;
    return 1;
}

const crs_t *dss_model_crs (dss_model_t *m, int32_t from, char *err, size_t err_len)
{
    if (m->crs && m->crs_from == from)
        return m->crs;
    crs_close (&m->crs);
    m->crs = crs_open (from, m->opts->srid, err, err_len);
    m->crs_from = from;
    return m->crs;
}

int dss_model_clear (dss_model_t *m)
{
    /* The coordinates survive: the old ones, then those of this circuit. */
    strmap_t map = m->kept_map;
    double *xy = m->kept_xy;
    uint32_t n = m->n_kept;
    size_t cap = m->cap_kept;
    m->kept_map = (strmap_t) {0};
    m->kept_xy = NULL;
    int rc = 0;
    for (uint32_t i = 0; i < m->n_bus && rc == 0; i++) {
        const dss_bus_t *b = &m->bus[i];
        if (!b->has_xy)
            continue;
        uint32_t k = strmap_get (&map, b->name);
        if (k == DSS_NONE) {
            if (VEC_RESERVE (xy, cap, 3 * ((size_t) n + 1)) != 0
                || strmap_put (&map, b->name, n) != 0) {
                rc = -1;
                break;
            }
            k = n++;
        }
        xy[3 * k] = b->x;
        xy[3 * k + 1] = b->y;
        xy[3 * k + 2] = b->geo;
    }
    const opendss_opts_t *opts = m->opts;
    opendss_report_t *rep = m->rep;
    crs_t *crs = m->crs;
    int32_t crs_from = m->crs_from;
    m->crs = NULL;
    dss_model_free (m);
    dss_model_init (m, opts, rep);
    m->crs = crs;
    m->crs_from = crs_from;
    m->kept_map = map;
    m->kept_xy = xy;
    m->n_kept = n;
    m->cap_kept = cap;
    return rc;
}

int dss_model_find_pd (dss_model_t *m, const char *ref, int **open, int **enabled,
                       const char **label)
{
    const char *dot = strchr (ref, '.');
    if (!dot)
        return -1;
    size_t n = (size_t) (dot - ref);
    const char *name = dot + 1;
    uint32_t i;
    if (n == 4 && strncmp (ref, "line", 4) == 0) {
        if ((i = strmap_get (&m->lines.map, name)) == DSS_NONE)
            return -1;
        dss_line_t *l = DSS_ITEM (m->lines, dss_line_t, i);
        *open = &l->open;
        *enabled = &l->enabled;
        *label = l->label;
        return 0;
    }
    int autotrans = n == 9 && strncmp (ref, "autotrans", 9) == 0;
    if ((n == 11 && strncmp (ref, "transformer", 11) == 0) || autotrans) {
        /* Both classes live in one table (dss_elem_table). */
        if ((i = strmap_get (&m->xfmrs.map, autotrans ? ref : name)) == DSS_NONE)
            return -1;
        dss_xfmr_t *x = DSS_ITEM (m->xfmrs, dss_xfmr_t, i);
        *open = &x->open;
        *enabled = &x->enabled;
        *label = x->label;
        return 0;
    }
    if ((n == 7 && strncmp (ref, "reactor", 7) == 0) || (n == 9 && strncmp (ref, "capacitor", 9) == 0)
        || (n == 5 && strncmp (ref, "fault", 5) == 0)) {
        if ((i = strmap_get (&m->pds.map, ref)) == DSS_NONE)
            return -1;
        dss_pd_t *p = DSS_ITEM (m->pds, dss_pd_t, i);
        *open = &p->open;
        *enabled = &p->enabled;
        *label = p->label;
        return 0;
    }
    return -1;
}

uint32_t dss_model_bus (dss_model_t *m, const char *spec, int *phases)
{
    char key[256];
    size_t i = 0;
    while (spec[i] && spec[i] != '.' && i + 1 < sizeof key) {
        key[i] = (char) tolower ((unsigned char) spec[i]);
        i++;
    }
    key[i] = '\0';
    int ph = 0;
    for (const char *p = spec + i; *p; p++)
        if (*p >= '1' && *p <= '9')
            ph++;
    if (phases)
        *phases = ph;
    if (!key[0])
        return DSS_NONE;
    uint32_t idx = strmap_get (&m->bus_map, key);
    if (idx != DSS_NONE)
        return idx;
    if (VEC_RESERVE (m->bus, m->cap_bus, (size_t) m->n_bus + 1) != 0)
        return DSS_NONE;
    dss_bus_t *b = &m->bus[m->n_bus];
    memset (b, 0, sizeof *b);
    b->name = dss_model_keep (m, key);
    if (!b->name || strmap_put (&m->bus_map, key, m->n_bus) != 0)
        return DSS_NONE;
    return m->n_bus++;
}
