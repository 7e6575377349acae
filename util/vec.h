/*
 * vec.h - the one way the project grows an array: capacity doubling with
 * overflow checks, and the old array left valid when memory runs out.
 *
 *     double *v = NULL; size_t n = 0, cap = 0;
 *     if (VEC_RESERVE (v, cap, n + 1) != 0) return err_fail (...);
 *     v[n++] = x;
 */
#ifndef RESIL_VEC_H
#define RESIL_VEC_H

#include <stddef.h>

/* Makes *ptr (an array of elements of elem_size bytes with room for *cap)
 * hold at least need elements: when it is too small, reallocates to the
 * larger of need and twice *cap (at least 8) and updates *ptr and *cap.
 * Returns 0, or -1 with *ptr and *cap unchanged when the size overflows or
 * realloc fails. The caller owns *ptr. */
int vec_reserve (void *ptr, size_t *cap, size_t need, size_t elem_size);

/* vec_reserve for a typed pointer variable and a size_t capacity. */
#define VEC_RESERVE(ptr, cap, need) vec_reserve (&(ptr), &(cap), (need), sizeof *(ptr))

/* One of a group of parallel arrays that share one capacity: the address
 * of its pointer variable and its element size. Write VEC_ITEM (p). */
typedef struct {
    void *ptr;
    size_t elem_size;
} vec_item_t;

#define VEC_ITEM(ptr) {&(ptr), sizeof *(ptr)}

/* vec_reserve for n parallel arrays sharing the capacity *cap: makes each
 * hold at least need elements (all grow to the same new capacity). Returns
 * 0, or -1 with *cap unchanged when one cannot grow; the arrays grown
 * before it stay valid, only larger than *cap says. */
int vec_reserve_all (size_t *cap, size_t need, const vec_item_t *items, size_t n);

/* Grows a full ring buffer: *ptr holds *cap elements in order from index
 * head on, wrapping at *cap. Afterwards *cap is larger and the same
 * elements run in order from head, wrapping at the new *cap (the wrapped
 * part is moved up past the old end). Returns 0, or -1 with the ring
 * unchanged. */
int vec_ring_grow (void *ptr, size_t *cap, size_t head, size_t elem_size);

/* vec_ring_grow for a typed pointer variable and a size_t capacity. */
#define VEC_RING_GROW(ptr, cap, head) vec_ring_grow (&(ptr), &(cap), (head), sizeof *(ptr))

#endif
