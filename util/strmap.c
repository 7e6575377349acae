/*
 * strmap.c - string -> index hash map (strmap.h).
 */
#include "strmap.h"

#include <stdlib.h>
#include <string.h>

static unsigned char s_fold (unsigned char c)
{
    return c >= 'A' && c <= 'Z' ? (unsigned char) (c - 'A' + 'a') : c;
}

/* FNV-1a over the key's bytes (folded in a nocase map). */
static uint64_t s_hash (const strmap_t *m, const char *s)
{
    uint64_t h = 1469598103934665603ULL;
    for (; *s; s++) {
        unsigned char c = (unsigned char) *s;
        h = (h ^ (m->nocase ? s_fold (c) : c)) * 1099511628211ULL;
    }
    return h;
}

static bool s_same (const strmap_t *m, const char *a, const char *b)
{
    if (!m->nocase)
        return strcmp (a, b) == 0;
    for (; *a && *b; a++, b++)
        if (s_fold ((unsigned char) *a) != s_fold ((unsigned char) *b))
            return false;
    return *a == *b;
}

void strmap_free (strmap_t *m)
{
    for (uint32_t i = 0; i < m->cap; i++)
        free (m->keys[i]);
    free (m->keys);
    free (m->vals);
    bool nocase = m->nocase;
    memset (m, 0, sizeof *m);
    m->nocase = nocase;
}

uint32_t strmap_get (const strmap_t *m, const char *key)
{
    if (!m->cap)
        return STRMAP_NONE;
    uint32_t i = (uint32_t) (s_hash (m, key) & (m->cap - 1));
    while (m->keys[i]) {
        if (s_same (m, m->keys[i], key))
            return m->vals[i];
        i = (i + 1) & (m->cap - 1);
    }
    return STRMAP_NONE;
}

/* Doubles the table (64 slots at first) and rehashes every key. 0 / -1. */
static int s_grow (strmap_t *m)
{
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
            uint32_t j = (uint32_t) (s_hash (m, m->keys[i]) & (cap - 1));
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
    return 0;
}

int strmap_put (strmap_t *m, const char *key, uint32_t val)
{
    if ((m->n + 1) * 2 > m->cap && s_grow (m) != 0)
        return -1;
    uint32_t i = (uint32_t) (s_hash (m, key) & (m->cap - 1));
    while (m->keys[i]) {
        if (s_same (m, m->keys[i], key)) {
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
