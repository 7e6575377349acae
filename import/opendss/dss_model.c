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
    }
    memset ((char *) t->items + (size_t) idx * t->size, 0, t->size);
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
