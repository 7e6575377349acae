/*
 * nearest.c - grid index for exact nearest-point queries (see nearest.h).
 *
 * The points are counting-sorted by cell once per reset into slot[]; each
 * cell owns the range [start[c], start[c+1]) of it, whose first live[c]
 * entries are the present points. Insertion and removal swap a point across
 * that boundary, so both are O(1) and nothing is allocated per query.
 */
#include "nearest.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct nearest_t {
    uint32_t n, cap, cells_cap;
    const double *x, *y;
    const uint32_t *id;
    uint32_t *own_id;      /* 0..n-1, the ids when the caller gives none */
    uint32_t own_cap;
    double x0, y0, cs;     /* grid origin and cell side */
    uint32_t gx, gy;
    uint32_t *cell;        /* cell of each point */
    uint32_t *slot;        /* points grouped by cell */
    uint32_t *where;       /* position of each point in slot */
    uint32_t *start;       /* gx*gy + 1 cell starts in slot */
    uint32_t *live;        /* present points of each cell */
    double slack;          /* distance margin covering rounding */
};

nearest_t *nearest_new (void)
{
    return calloc (1, sizeof (nearest_t));
}

void nearest_destroy (nearest_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    nearest_t *self = *self_p;
    free (self->cell);
    free (self->slot);
    free (self->where);
    free (self->start);
    free (self->live);
    free (self->own_id);
    free (self);
    *self_p = NULL;
}

static int s_grow (uint32_t **p, size_t n)
{
    uint32_t *q = realloc (*p, n * sizeof (uint32_t));
    if (!q)
        return -1;
    *p = q;
    return 0;
}

/* Cell index along one axis of coordinate v, clamped into the grid. */
static uint32_t s_axis_cell (double v, double v0, double cs, uint32_t g)
{
    double t = (v - v0) / cs;
    if (!(t > 0.0))
        return 0;
    if (t >= (double) g)
        return g - 1;
    return (uint32_t) t;
}

int nearest_reset (nearest_t *self, uint32_t n, const double *x, const double *y,
                   const uint32_t *id)
{
    self->n = n;
    self->x = x;
    self->y = y;
    if (!id) {
        if (n > self->own_cap) {
            if (s_grow (&self->own_id, n))
                return -1;
            self->own_cap = n;
        }
        for (uint32_t i = 0; i < n; i++)
            self->own_id[i] = i;
        id = self->own_id;
    }
    self->id = id;
    double x0 = 0.0, x1 = 0.0, y0 = 0.0, y1 = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        if (i == 0 || x[i] < x0)
            x0 = x[i];
        if (i == 0 || x[i] > x1)
            x1 = x[i];
        if (i == 0 || y[i] < y0)
            y0 = y[i];
        if (i == 0 || y[i] > y1)
            y1 = y[i];
    }
    double w = x1 - x0, h = y1 - y0;
    double target = n > 2 ? n / 2.0 : 1.0;
    double cs;
    if (w > 0.0 && h > 0.0)
        cs = sqrt (w * h / target);
    else
        cs = (w > h ? w : h) / target;
    if (!(cs > 0.0))
        cs = 1.0;
    /* Long thin boxes: keep the cell count near the target either way. */
    double fx = floor (w / cs) + 1.0, fy = floor (h / cs) + 1.0;
    while (fx * fy > 4.0 * target + 4.0) {
        cs *= 1.5;
        fx = floor (w / cs) + 1.0;
        fy = floor (h / cs) + 1.0;
    }
    self->x0 = x0;
    self->y0 = y0;
    self->cs = cs;
    self->gx = (uint32_t) fx;
    self->gy = (uint32_t) fy;
    /* Relative 1e-9 of the coordinates' magnitude: orders above the
     * rounding of any distance or cell computation here. */
    self->slack = 1e-9 * (fabs (x0) + fabs (y0) + fabs (x1) + fabs (y1) + cs) + 1e-300;
    uint32_t cells = self->gx * self->gy;
    if (n > self->cap) {
        if (s_grow (&self->cell, n) || s_grow (&self->slot, n) || s_grow (&self->where, n))
            return -1;
        self->cap = n;
    }
    if (cells + 1 > self->cells_cap) {
        if (s_grow (&self->start, (size_t) cells + 1) || s_grow (&self->live, cells))
            return -1;
        self->cells_cap = cells + 1;
    }
    memset (self->start, 0, ((size_t) cells + 1) * sizeof (uint32_t));
    memset (self->live, 0, (size_t) cells * sizeof (uint32_t));
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = s_axis_cell (y[i], y0, cs, self->gy) * self->gx
                     + s_axis_cell (x[i], x0, cs, self->gx);
        self->cell[i] = c;
        self->start[c + 1]++;
    }
    for (uint32_t c = 0; c < cells; c++)
        self->start[c + 1] += self->start[c];
    /* live[] doubles as the fill cursor, then is cleared again. */
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = self->cell[i];
        uint32_t s = self->start[c] + self->live[c]++;
        self->slot[s] = i;
        self->where[i] = s;
    }
    memset (self->live, 0, (size_t) cells * sizeof (uint32_t));
    return 0;
}

static void s_swap_slots (nearest_t *self, uint32_t a, uint32_t b)
{
    uint32_t pa = self->slot[a], pb = self->slot[b];
    self->slot[a] = pb;
    self->slot[b] = pa;
    self->where[pb] = a;
    self->where[pa] = b;
}

void nearest_insert (nearest_t *self, uint32_t i)
{
    uint32_t c = self->cell[i];
    s_swap_slots (self, self->where[i], self->start[c] + self->live[c]);
    self->live[c]++;
}

void nearest_remove (nearest_t *self, uint32_t i)
{
    uint32_t c = self->cell[i];
    self->live[c]--;
    s_swap_slots (self, self->where[i], self->start[c] + self->live[c]);
}

void nearest_insert_all (nearest_t *self)
{
    uint32_t cells = self->gx * self->gy;
    for (uint32_t c = 0; c < cells; c++)
        self->live[c] = self->start[c + 1] - self->start[c];
}

typedef struct {
    uint32_t best;
    double best_d;
} best_t;

static void s_scan_cell (const nearest_t *self, uint32_t c, double px, double py, best_t *b)
{
    const uint32_t *s = self->slot + self->start[c];
    for (uint32_t k = 0; k < self->live[c]; k++) {
        uint32_t i = s[k];
        double dx = self->x[i] - px, dy = self->y[i] - py;
        double d = dx * dx + dy * dy;
        if (b->best == NEAREST_NONE || d < b->best_d
            || (d == b->best_d && self->id[i] < self->id[b->best])) {
            b->best = i;
            b->best_d = d;
        }
    }
}

uint32_t nearest_query (const nearest_t *self, double px, double py)
{
    best_t b = {NEAREST_NONE, 0.0};
    if (self->n == 0)
        return NEAREST_NONE;
    const int64_t gx = self->gx, gy = self->gy;
    const int64_t ci = s_axis_cell (px, self->x0, self->cs, self->gx);
    const int64_t cj = s_axis_cell (py, self->y0, self->cs, self->gy);
    for (int64_t r = 0;; r++) {
        int64_t ilo = ci - r < 0 ? 0 : ci - r, ihi = ci + r >= gx ? gx - 1 : ci + r;
        if (r == 0)
            s_scan_cell (self, (uint32_t) (cj * gx + ci), px, py, &b);
        else {
            if (cj - r >= 0)
                for (int64_t i = ilo; i <= ihi; i++)
                    s_scan_cell (self, (uint32_t) ((cj - r) * gx + i), px, py, &b);
            if (cj + r < gy)
                for (int64_t i = ilo; i <= ihi; i++)
                    s_scan_cell (self, (uint32_t) ((cj + r) * gx + i), px, py, &b);
            int64_t jl = cj - r + 1 < 0 ? 0 : cj - r + 1, jh = cj + r - 1 >= gy ? gy - 1 : cj + r - 1;
            if (ci - r >= 0)
                for (int64_t j = jl; j <= jh; j++)
                    s_scan_cell (self, (uint32_t) (j * gx + ci - r), px, py, &b);
            if (ci + r < gx)
                for (int64_t j = jl; j <= jh; j++)
                    s_scan_cell (self, (uint32_t) (j * gx + ci + r), px, py, &b);
        }
        /* Distance from the query to the nearest cell outside ring r. */
        double bound = INFINITY;
        if (ci + r + 1 < gx) {
            double d = self->x0 + (double) (ci + r + 1) * self->cs - px;
            bound = d < bound ? d : bound;
        }
        if (ci - r - 1 >= 0) {
            double d = px - (self->x0 + (double) (ci - r) * self->cs);
            bound = d < bound ? d : bound;
        }
        if (cj + r + 1 < gy) {
            double d = self->y0 + (double) (cj + r + 1) * self->cs - py;
            bound = d < bound ? d : bound;
        }
        if (cj - r - 1 >= 0) {
            double d = py - (self->y0 + (double) (cj - r) * self->cs);
            bound = d < bound ? d : bound;
        }
        if (bound == INFINITY)
            return b.best; /* every cell visited */
        if (b.best != NEAREST_NONE) {
            double m = bound - self->slack;
            if (m > 0.0 && m * m > b.best_d * (1.0 + 1e-9))
                return b.best;
        }
    }
}
