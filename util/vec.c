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
