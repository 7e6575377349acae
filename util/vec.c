/*
 * vec.c - growable arrays (vec.h).
 */
#include "vec.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int vec_reserve (void *ptr, size_t *cap, size_t need, size_t elem_size)
{
    if (need <= *cap)
        return 0;
    /* The larger of need and twice the capacity (at least 8), as vec.h
     * says: pushes one at a time reallocate once per doubling, and a
     * caller that asks for much more at once gets just that. When the
     * doubling would not fit in a size_t, need alone is tried. */
    size_t limit = elem_size ? SIZE_MAX / elem_size : SIZE_MAX;
    size_t want = *cap <= SIZE_MAX / 2 ? *cap * 2 : SIZE_MAX;
    if (want < 8)
        want = 8;
    if (want < need)
        want = need;
    if (want > limit)
        want = need;
    if (want > limit)
        return -1;
    void *old;
    memcpy (&old, ptr, sizeof old);
    void *grown = realloc (old, want * elem_size);
    if (!grown)
        return -1;
    memcpy (ptr, &grown, sizeof grown);
    *cap = want;
    return 0;
}

int vec_reserve_all (size_t *cap, size_t need, const vec_item_t *items, size_t n)
{
    if (need <= *cap)
        return 0;
    size_t grown = *cap;
    for (size_t i = 0; i < n; i++) {
        /* Every array starts from the shared capacity, so each reaches the
         * same new one. */
        grown = *cap;
        if (vec_reserve (items[i].ptr, &grown, need, items[i].elem_size) != 0)
            return -1;
    }
    *cap = grown;
    return 0;
}

int vec_ring_grow (void *ptr, size_t *cap, size_t head, size_t elem_size)
{
    size_t old = *cap;
    if (old == SIZE_MAX || vec_reserve (ptr, cap, old + 1, elem_size) != 0)
        return -1;
    /* vec_reserve at least doubles (or makes 8), so there is room for the
     * head elements after the old end. */
    if (head > 0 && old > 0) {
        char *base;
        memcpy (&base, ptr, sizeof base);
        memcpy (base + old * elem_size, base, head * elem_size);
    }
    return 0;
}
