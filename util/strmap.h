/*
 * strmap.h - a hash map from a string to a uint32_t, for the common case of
 * finding an item of an array by its name: the map holds the item's index
 * and the array stays where it is. The OpenDSS importer keys its buses,
 * elements and "bus:bus" pairs with it, the SWMM importer its nodes and
 * links.
 *
 * Keys are copied into the map and compared byte for byte, or ASCII
 * case-insensitively in a map made with nocase set (SWMM names: the map
 * then keeps the first spelling it was given). Open addressing with linear
 * probing; the table doubles when half full.
 */
#ifndef RESIL_STRMAP_H
#define RESIL_STRMAP_H

#include <stdbool.h>
#include <stdint.h>

/* What strmap_get returns for a key that is not in the map. */
#define STRMAP_NONE UINT32_MAX

/* A zeroed strmap_t is an empty, case-sensitive map; set nocase before the
 * first strmap_put for a case-insensitive one. */
typedef struct {
    char **keys;
    uint32_t *vals;
    uint32_t cap, n;
    bool nocase; /* compare and hash keys with A-Z folded to a-z */
} strmap_t;

/* Frees the keys and the slots and leaves an empty map of the same kind
 * (nocase kept). */
void strmap_free (strmap_t *m);

/* The value stored under key, STRMAP_NONE when there is none. */
uint32_t strmap_get (const strmap_t *m, const char *key);

/* Stores val under key (copied), replacing any value there. 0, or -1 when
 * out of memory (the map is then unchanged or holds the key). */
int strmap_put (strmap_t *m, const char *key, uint32_t val);

#endif
