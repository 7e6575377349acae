/*
 * dss_map.c - string -> index hash map for the OpenDSS importer (dss_map.h).
 */
#include "dss_map.h"

#include <stdlib.h>
#include <string.h>

static uint64_t s_hash (const char *s)
{
    uint64_t h = 1469598103934665603ULL;
    for (; *s; s++)
        h = (h ^ (unsigned char) *s) * 1099511628211ULL;
    return h;
}

void dss_map_free (dss_map_t *m)
{
    for (uint32_t i = 0; i < m->cap; i++)
        free (m->keys[i]);
    free (m->keys);
    free (m->vals);
    memset (m, 0, sizeof *m);
}

uint32_t dss_map_get (const dss_map_t *m, const char *key)
{
    if (!m->cap)
        return UINT32_MAX;
    uint32_t i = (uint32_t) (s_hash (key) & (m->cap - 1));
    while (m->keys[i]) {
        if (strcmp (m->keys[i], key) == 0)
            return m->vals[i];
        i = (i + 1) & (m->cap - 1);
    }
    return UINT32_MAX;
}

int dss_map_put (dss_map_t *m, const char *key, uint32_t val)
{
    if ((m->n + 1) * 2 > m->cap) {
        uint32_t cap = m->cap ? m->cap * 2 : 64;
        char **keys = calloc (cap, sizeof *keys);
        uint32_t *vals = calloc (cap, sizeof *vals);
        if (!keys || !vals) {
            free (keys);
            free (vals);
            return -1;
        }
        for (uint32_t i = 0; i < m->cap; i++)
            if (m->keys[i]) {
                uint32_t j = (uint32_t) (s_hash (m->keys[i]) & (cap - 1));
                while (keys[j])
                    j = (j + 1) & (cap - 1);
                keys[j] = m->keys[i];
                vals[j] = m->vals[i];
            }
        free (m->keys);
        free (m->vals);
        m->keys = keys;
        m->vals = vals;
        m->cap = cap;
    }
    uint32_t i = (uint32_t) (s_hash (key) & (m->cap - 1));
    while (m->keys[i]) {
        if (strcmp (m->keys[i], key) == 0) {
            m->vals[i] = val;
            return 0;
        }
        i = (i + 1) & (m->cap - 1);
    }
    m->keys[i] = strdup (key);
    if (!m->keys[i])
        return -1;
    m->vals[i] = val;
    m->n++;
    return 0;
}
