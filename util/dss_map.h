/*
 * dss_map.h - the OpenDSS importer's hash map from a lower-case name (bus,
 * element, "bus:bus" pair) to an index in one of its arrays. Open
 * addressing with linear probing; keys are copied.
 */
#ifndef RESIL_DSS_MAP_H
#define RESIL_DSS_MAP_H

#include <stdint.h>

/* A zeroed dss_map_t is an empty map. */
typedef struct {
    char **keys;
    uint32_t *vals;
    uint32_t cap, n;
} dss_map_t;

/* Frees the keys and the slots and leaves an empty map. */
void dss_map_free (dss_map_t *m);

/* The index stored under key, UINT32_MAX when there is none. */
uint32_t dss_map_get (const dss_map_t *m, const char *key);

/* Stores val under key (copied), replacing any value there. 0, or -1 when
 * out of memory (the map is then unchanged or holds the key). */
int dss_map_put (dss_map_t *m, const char *key, uint32_t val);

#endif
