/*
 * synth.c - the deterministic synthetic study-area generator (see synth.h).
 *
 * Construction, per substation service cell (docs/synthetic.md has the
 * picture and the numbers):
 *   - substations sit on a regular grid, each near the centre of its cell;
 *     the cell is split into blocks and each block is one feeder's
 *     territory, rooted at its own breaker bus beside the substation;
 *   - the feeder's primary runs from the substation along streets
 *     (a Manhattan path) to its block, then as a spine through the block;
 *   - at every cross street of the spine, laterals branch off on both
 *     sides; distribution transformers stand along the laterals;
 *   - each transformer feeds short secondary chains along the block faces;
 *     every secondary node serves a few premises through one service drop
 *     each, and every premise holds one customer point (mostly one
 *     customer, sometimes a multi-unit building of 2-20).
 *
 * The generator runs twice with identically seeded structure draws: the
 * first pass only counts nodes, edges and customers and measures the
 * footprint, the second writes straight into an area_t allocated with the
 * exact counts. That keeps the city (a few hundred thousand components) to
 * one allocation per array and no per-element malloc. Attribute draws
 * (overhead flags, vegetation jitter, customers per premise) come from a
 * second generator used only in the writing pass, so they cannot shift the
 * structure between passes.
 */
#include "synth.h"
#include "errmsg.h"
#include "rng.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* HRRR's 3 km grid; patches are aligned to multiples of it in the CRS so
 * that two areas in the same CRS share patch edges. */
#define PATCH_SIZE_M 3000.0
/* Distance kept between a lateral's end and its block edge: the service
 * drops beyond it (up to 48 m) stay inside the block, so neighbouring
 * feeders do not interleave and the area stays inside its footprint. */
#define BLOCK_MARGIN_M 50.0
/* How far the secondaries of the last lateral can reach along the spine
 * (two spans of at most 45 m); the spine stops this much short of the
 * margin for the same reason. */
#define SEC_REACH_M 90.0
/* Spacing of the breaker buses of one substation's feeders. */
#define BUS_SPACING_M 4.0
/* Lattice spacings of the two octaves of the vegetation field: tree cover
 * varies between neighbourhoods (2 km) and between a few blocks (500 m). */
#define VEG_COARSE_M 2000.0
#define VEG_FINE_M 500.0
/* Where lift stations draw power (docs/synthetic.md, "Sewer network").
 * The city's lift stations mostly have a dedicated underground supply from
 * their substation's bus: they draw from a feeder root, which wind cannot
 * de-energise. PUMPS_EXPOSED_CITY of them, drawn by seed, are instead tapped
 * off an overhead feeder trunk just below its first overhead span, so only
 * that trunk span's failure - which also blacks out the whole feeder behind
 * it, a severe outage - takes them down. Those two numbers are what makes
 * flooding rare and confined to the severe-outage tail. The tiny area's two
 * pumps draw from the most exposed bus of their feeder (the longest
 * overhead supply path) so that its short test runs do flood. */
#define PUMPS_EXPOSED_CITY 3
typedef enum {
    SUPPLY_TRUNK = 0,   /* root, or below the first overhead trunk span */
    SUPPLY_EXPOSED = 1  /* the feeder's bus with the longest overhead path */
} pump_supply_t;
/* The wet well stands this far beside the bus that feeds it. */
#define WET_WELL_OFFSET_M 25.0
/* Lattice nodes (manholes) are moved up to this share of the spacing off
 * the regular grid, and interior polyline vertices up to this many metres
 * off the straight line, so the network does not look ruled. */
#define SEW_JITTER 0.15
#define SEW_BEND_M 8.0

typedef struct {
    const char *name;
    double x0, y0;             /* south-west corner of the substation grid */
    uint32_t sub_nx, sub_ny;   /* substations on a grid */
    double cell_w, cell_h;     /* service cell of one substation */
    uint32_t blk_nx, blk_ny;   /* feeder blocks per cell, one feeder each */
    double sub_jitter;         /* max substation offset from its cell centre */
    double lat_gap[2];         /* spacing of lateral branch points on the spine */
    double xf_gap[2];          /* spacing of transformers along a lateral */
    uint32_t sec_chains;       /* secondary chains per transformer: 1 or 2 */
    uint32_t prem_max;         /* premises per secondary node: 1..prem_max */
    uint32_t prem_max_core;    /* the same inside the downtown core */
    double p_multi;            /* share of multi-unit premises */
    double p_multi_core;
    double core_x, core_y, core_r; /* downtown centre and radius; r = 0: none */
    uint32_t n_depots;
    double depot_f[8][2];      /* depot positions, fractions of the grid extent */
    /* Sewer layer (docs/synthetic.md, "Sewer network"). */
    uint32_t sew_group_x, sew_group_y; /* substation cells per sewershed */
    double sew_step;           /* street-lattice spacing of the collection sewers */
    pump_supply_t pump_supply; /* which bus feeds each lift station */
    uint32_t pumps_exposed;    /* SUPPLY_TRUNK: stations on an overhead trunk */
} preset_t;

/* Underground shares by kind, inside and outside the downtown core. A
 * resilience analyst expects a dense core to be mostly cabled and the
 * residential rest mostly overhead; Detroit's own mix is not public, so
 * these are stated assumptions (docs/synthetic.md). The service flag only
 * matters for imported data: the topology ablation overrides it. */
static const double s_underground_core[KIND_COUNT] = {0.70, 0.50, 0.55, 0.80};
static const double s_underground_rest[KIND_COUNT] = {0.15, 0.08, 0.10, 0.30};

static const preset_t s_presets[] = {
    {
        /* Detroit footprint in UTM 17N: 25 km x 20 km, 10 x 7 substations,
         * 9 feeders each = 630 feeders. Downtown sits near the river in the
         * south-east, around (331000, 4686500). */
        .name = "city",
        .x0 = 315000.0, .y0 = 4680000.0,
        .sub_nx = 10, .sub_ny = 7,
        .cell_w = 2500.0, .cell_h = 20000.0 / 7.0,
        .blk_nx = 3, .blk_ny = 3,
        .sub_jitter = 150.0,
        .lat_gap = {130.0, 200.0},
        .xf_gap = {60.0, 110.0},
        .sec_chains = 2,
        .prem_max = 5, .prem_max_core = 6,
        .p_multi = 0.06, .p_multi_core = 0.22,
        .core_x = 331000.0, .core_y = 4686500.0, .core_r = 3000.0,
        .n_depots = 7,
        .depot_f = {{0.15, 0.20}, {0.50, 0.12}, {0.85, 0.20}, {0.15, 0.80},
                    {0.50, 0.88}, {0.85, 0.80}, {0.62, 0.45}},
        /* 5 x 7 sewersheds of 5 km x 2.9 km, one lift station each, sewers
         * every 200 m: 35 pumps and about 12,000 conduits. */
        .sew_group_x = 2, .sew_group_y = 1,
        .sew_step = 200.0,
        .pump_supply = SUPPLY_TRUNK, .pumps_exposed = PUMPS_EXPOSED_CITY,
    },
    {
        /* Two substations 1.5 km apart, two feeders each, sparse suburban
         * density: a few hundred customers, enough structure (primaries,
         * laterals, secondaries, services) for every code path. */
        .name = "tiny",
        .x0 = 325500.0, .y0 = 4687500.0,
        .sub_nx = 2, .sub_ny = 1,
        .cell_w = 1500.0, .cell_h = 1000.0,
        .blk_nx = 2, .blk_ny = 1,
        .sub_jitter = 0.0,
        .lat_gap = {170.0, 250.0},
        .xf_gap = {110.0, 160.0},
        .sec_chains = 1,
        .prem_max = 2, .prem_max_core = 2,
        .p_multi = 0.05, .p_multi_core = 0.05,
        .core_x = 0.0, .core_y = 0.0, .core_r = 0.0,
        .n_depots = 2,
        .depot_f = {{0.25, 0.20}, {0.75, 0.80}},
        /* One sewershed per substation, sewers every 250 m: 2 pumps and
         * 48 conduits. */
        .sew_group_x = 1, .sew_group_y = 1,
        .sew_step = 250.0,
        .pump_supply = SUPPLY_EXPOSED, .pumps_exposed = 0,
    },
};
#define PRESET_COUNT ((uint32_t) (sizeof s_presets / sizeof s_presets[0]))

/* A smooth random field on [0, 1]: values on a square lattice, blended with
 * smoothstep weights, so nearby points get similar values. */
typedef struct {
    double x0, y0, step;
    uint32_t nx, ny;
    float *v;
} field_t;

typedef struct {
    const preset_t *ps;
    area_t *area;          /* NULL in the counting pass */
    rng_t rng;             /* structure: identical in both passes */
    rng_t attr;            /* attributes: writing pass only */
    field_t veg_coarse, veg_fine;
    uint32_t n_nodes, n_edges, n_cust, n_feeders;
    uint32_t root;         /* root node of the feeder being built */
    double min_x, min_y, max_x, max_y;
} builder_t;

uint32_t synth_preset_count (void)
{
    return PRESET_COUNT;
}

const char *synth_preset_name (uint32_t i)
{
    return i < PRESET_COUNT ? s_presets[i].name : NULL;
}

static int s_field_init (field_t *f, double x0, double y0, double w, double h,
                       double step, rng_t *r)
{
    f->x0 = x0;
    f->y0 = y0;
    f->step = step;
    f->nx = (uint32_t) ceil (w / step) + 2;
    f->ny = (uint32_t) ceil (h / step) + 2;
    f->v = malloc ((size_t) f->nx * f->ny * sizeof *f->v);
    if (!f->v)
        return -1;
    for (size_t i = 0; i < (size_t) f->nx * f->ny; i++)
        f->v[i] = (float) rng_uniform (r);
    return 0;
}

static double s_smoothstep (double t)
{
    return t * t * (3.0 - 2.0 * t);
}

static double s_field_at (const field_t *f, double x, double y)
{
    double gx = (x - f->x0) / f->step, gy = (y - f->y0) / f->step;
    if (gx < 0)
        gx = 0;
    if (gy < 0)
        gy = 0;
    uint32_t ix = (uint32_t) gx, iy = (uint32_t) gy;
    if (ix > f->nx - 2)
        ix = f->nx - 2;
    if (iy > f->ny - 2)
        iy = f->ny - 2;
    double tx = s_smoothstep (fmin (1.0, gx - ix)), ty = s_smoothstep (fmin (1.0, gy - iy));
    const float *row0 = f->v + (size_t) iy * f->nx, *row1 = row0 + f->nx;
    double a = row0[ix] + (row0[ix + 1] - row0[ix]) * tx;
    double b = row1[ix] + (row1[ix + 1] - row1[ix]) * tx;
    return a + (b - a) * ty;
}

static bool s_in_core (const preset_t *ps, double x, double y)
{
    if (ps->core_r <= 0)
        return false;
    double dx = x - ps->core_x, dy = y - ps->core_y;
    return dx * dx + dy * dy <= ps->core_r * ps->core_r;
}

/* Vegetation exposure: two octaves of smooth noise, thinned towards the
 * paved downtown core, plus a little per-span variation (one tree more or
 * less). */
static float s_vegetation_at (builder_t *b, double x, double y)
{
    const preset_t *ps = b->ps;
    double n = 0.6 * s_field_at (&b->veg_coarse, x, y) + 0.4 * s_field_at (&b->veg_fine, x, y);
    double urban = 1.0;
    if (ps->core_r > 0) {
        double d = hypot (x - ps->core_x, y - ps->core_y);
        urban = 0.35 + 0.65 * fmin (1.0, d / (2.5 * ps->core_r));
    }
    double v = 1.1 * n * urban + rng_range (&b->attr, -0.08, 0.08);
    return (float) fmin (1.0, fmax (0.0, v));
}

static uint32_t s_add_node (builder_t *b, double x, double y)
{
    if (b->area) {
        b->area->node_x[b->n_nodes] = x;
        b->area->node_y[b->n_nodes] = y;
    } else {
        b->min_x = fmin (b->min_x, x);
        b->min_y = fmin (b->min_y, y);
        b->max_x = fmax (b->max_x, x);
        b->max_y = fmax (b->max_y, y);
    }
    return b->n_nodes++;
}

/* Adds the component from -> to (from upstream). Every span leaving a
 * feeder root is the substation getaway and is cabled underground, as it is
 * in practice; otherwise the flag follows the kind and neighbourhood. */
static void s_add_edge (builder_t *b, uint32_t from, uint32_t to, int kind, uint32_t feeder)
{
    if (b->area) {
        area_t *a = b->area;
        uint32_t e = b->n_edges;
        double x0 = a->node_x[from], y0 = a->node_y[from];
        double x1 = a->node_x[to], y1 = a->node_y[to];
        double mx = 0.5 * (x0 + x1), my = 0.5 * (y0 + y1);
        a->edge_from[e] = from;
        a->edge_to[e] = to;
        a->edge_kind[e] = (uint8_t) kind;
        a->edge_feeder[e] = feeder;
        a->edge_length[e] = hypot (x1 - x0, y1 - y0);
        double p_under = s_in_core (b->ps, mx, my) ? s_underground_core[kind]
                                                  : s_underground_rest[kind];
        bool under = rng_uniform (&b->attr) < p_under || from == b->root;
        a->edge_overhead[e] = under ? 0 : 1;
        a->edge_veg[e] = s_vegetation_at (b, mx, my);
    }
    b->n_edges++;
}

static void s_add_customer (builder_t *b, uint32_t node, double x, double y)
{
    if (b->area) {
        area_t *a = b->area;
        uint32_t c = b->n_cust;
        bool core = s_in_core (b->ps, x, y);
        double p_multi = core ? b->ps->p_multi_core : b->ps->p_multi;
        a->cust_x[c] = x;
        a->cust_y[c] = y;
        a->cust_node[c] = node;
        a->cust_count[c] = rng_uniform (&b->attr) < p_multi ? 2 + rng_below (&b->attr, 19) : 1;
    }
    b->n_cust++;
}

/* Runs a chain of components of one kind from node `from` at (*x, *y)
 * along the unit direction (dx, dy) for `len` metres, with steps drawn from
 * [lo, hi]; the last step absorbs the remainder so the chain ends exactly at
 * len. Updates (*x, *y) to the end and returns the last node. */
static uint32_t s_add_chain (builder_t *b, uint32_t from, double *x, double *y,
                           double dx, double dy, double len, double lo, double hi,
                           int kind, uint32_t feeder)
{
    double done = 0;
    while (len - done > 1e-6) {
        double rest = len - done;
        double step = rng_range (&b->rng, lo, hi);
        if (rest - step < lo)
            step = rest <= hi ? rest : 0.5 * rest;
        done += step;
        *x += dx * step;
        *y += dy * step;
        uint32_t n = s_add_node (b, *x, *y);
        s_add_edge (b, from, n, kind, feeder);
        from = n;
    }
    return from;
}

/* Secondaries and service drops of one transformer at node t (tx, ty):
 * chains run along (ax, ay), the block face; premises sit beside each
 * secondary node, offset across the chain by the drop length. */
static void s_add_transformer (builder_t *b, uint32_t t, double tx, double ty,
                             double ax, double ay, uint32_t feeder)
{
    const preset_t *ps = b->ps;
    uint32_t chains = ps->sec_chains;
    double first_side = ps->sec_chains == 1 && rng_uniform (&b->rng) < 0.5 ? -1.0 : 1.0;
    uint32_t pmax = s_in_core (ps, tx, ty) ? ps->prem_max_core : ps->prem_max;
    for (uint32_t c = 0; c < chains; c++) {
        double side = c == 0 ? first_side : -first_side;
        uint32_t nseg = rng_uniform (&b->rng) < 0.4 ? 2 : 1;
        uint32_t prev = t;
        double x = tx, y = ty;
        for (uint32_t s = 0; s < nseg; s++) {
            double step = rng_range (&b->rng, 30.0, 45.0);
            x += side * ax * step;
            y += side * ay * step;
            uint32_t sn = s_add_node (b, x, y);
            s_add_edge (b, prev, sn, KIND_SECONDARY, feeder);
            prev = sn;
            uint32_t np = 1 + rng_below (&b->rng, pmax);
            for (uint32_t p = 0; p < np; p++) {
                /* Across the chain is (ay, -ax) or its opposite. */
                double across = (p % 2 == 0) ? 1.0 : -1.0;
                double drop = rng_range (&b->rng, 15.0, 40.0);
                double along = rng_range (&b->rng, -8.0, 8.0);
                double px = x + across * ay * drop + ax * along;
                double py = y - across * ax * drop + ay * along;
                uint32_t pn = s_add_node (b, px, py);
                s_add_edge (b, sn, pn, KIND_SERVICE, feeder);
                s_add_customer (b, pn, px, py);
            }
        }
    }
}

/* A straight line of the network being laid from a node: its last node
 * prev at (x, y), its direction (dx, dy), its length and how much of it is
 * laid. */
typedef struct {
    uint32_t prev;
    double x, y, dx, dy, len, done;
} line_t;

/* Lays the line's next span: a step drawn from gap (cut to what is left),
 * a node there and an edge of kind to it, which becomes l->prev. Returns
 * false, drawing nothing, when less than gap[0] is left. */
static bool s_line_next (builder_t *b, line_t *l, const double gap[2], int kind,
                         uint32_t feeder)
{
    if (l->len - l->done < gap[0])
        return false;
    double step = rng_range (&b->rng, gap[0], gap[1]);
    if (l->done + step > l->len)
        step = l->len - l->done;
    l->done += step;
    l->x += l->dx * step;
    l->y += l->dy * step;
    uint32_t n = s_add_node (b, l->x, l->y);
    s_add_edge (b, l->prev, n, kind, feeder);
    l->prev = n;
    return true;
}

/* A lateral from spine node s at (x, y) along (dx, dy) for len metres, a
 * transformer at each of its nodes. */
static void s_add_lateral (builder_t *b, uint32_t s, double x, double y,
                           double dx, double dy, double len, uint32_t feeder)
{
    line_t l = {.prev = s, .x = x, .y = y, .dx = dx, .dy = dy, .len = len};
    while (s_line_next (b, &l, b->ps->xf_gap, KIND_LATERAL, feeder))
        /* Secondaries run perpendicular to the lateral. */
        s_add_transformer (b, l.prev, l.x, l.y, dy, dx, feeder);
}

/* A spine arm from node s at (x, y) along (dx, dy) for len metres; at each
 * cross street laterals branch off on both sides, reaching lat_pos metres
 * on the positive side (-dy, dx) and lat_neg on the other (the distances to
 * the block edges). */
static void s_add_spine (builder_t *b, uint32_t s, double x, double y, double dx, double dy,
                         double len, double lat_neg, double lat_pos, uint32_t feeder)
{
    line_t l = {.prev = s, .x = x, .y = y, .dx = dx, .dy = dy, .len = len};
    while (s_line_next (b, &l, b->ps->lat_gap, KIND_PRIMARY, feeder)) {
        /* Perpendicular (-dy, dx) is the positive side. */
        s_add_lateral (b, l.prev, l.x, l.y, -dy, dx, lat_pos, feeder);
        s_add_lateral (b, l.prev, l.x, l.y, dy, -dx, lat_neg, feeder);
    }
}

/* One feeder serving the block [bx0, bx1] x [by0, by1] from the substation
 * at (sx, sy); k is the feeder's bay at the substation. */
static void s_add_feeder (builder_t *b, double sx, double sy, double bx0, double by0,
                        double bx1, double by1, uint32_t k)
{
    uint32_t f = b->n_feeders++;
    double rx = sx + BUS_SPACING_M * k, ry = sy;
    uint32_t root = s_add_node (b, rx, ry);
    b->root = root;
    if (b->area)
        b->area->feeder_root[f] = root;

    const double m = BLOCK_MARGIN_M, reach = m + SEC_REACH_M;
    const double seg_lo = 150.0, seg_hi = 280.0; /* primary spans on the way */
    bool inside = bx0 < rx && rx < bx1 && by0 < ry && ry < by1;
    if (inside) {
        /* The substation's own block: two spine arms east and west along
         * the street through the substation, laterals north and south. */
        s_add_spine (b, root, rx, ry, 1.0, 0.0, bx1 - reach - rx, ry - by0 - m, by1 - m - ry, f);
        s_add_spine (b, root, rx, ry, -1.0, 0.0, rx - bx0 - reach, by1 - m - ry, ry - by0 - m, f);
        return;
    }
    /* The spine runs on the substation's own street when that street
     * crosses the middle of the block (no dog-leg of a few metres), else on
     * the street nearest to it, at least 30 % of the block in. */
    bool vertical = ry < by0 || ry > by1;
    double ex, ey, dx, dy, spine_len;
    if (vertical) {
        double q = 0.3 * (bx1 - bx0);
        ex = fmin (bx1 - q, fmax (bx0 + q, rx));
        ey = ry < by0 ? by0 : by1;
        dx = 0.0;
        dy = ry < by0 ? 1.0 : -1.0;
        spine_len = (by1 - by0) - reach;
    } else {
        double q = 0.3 * (by1 - by0);
        ex = rx <= bx0 ? bx0 : bx1;
        ey = fmin (by1 - q, fmax (by0 + q, ry));
        dx = rx <= bx0 ? 1.0 : -1.0;
        dy = 0.0;
        spine_len = (bx1 - bx0) - reach;
    }
    /* A dog-leg shorter than a span is no street: stay on the substation's. */
    if (fabs (ex - rx) < 60.0)
        ex = rx;
    if (fabs (ey - ry) < 60.0)
        ey = ry;
    /* Street path from the substation: along x first, then along y. */
    uint32_t at = root;
    double x = rx, y = ry;
    if (fabs (ex - x) > 1.0)
        at = s_add_chain (b, at, &x, &y, ex > x ? 1.0 : -1.0, 0.0, fabs (ex - x),
                        seg_lo, seg_hi, KIND_PRIMARY, f);
    if (fabs (ey - y) > 1.0)
        at = s_add_chain (b, at, &x, &y, 0.0, ey > y ? 1.0 : -1.0, fabs (ey - y),
                        seg_lo, seg_hi, KIND_PRIMARY, f);
    /* Half-widths of the block on the positive side (-dy, dx) and the
     * negative side of the spine. */
    double pos, neg;
    if (vertical) {
        /* (-dy, dx) = (-dy, 0): west when heading north. */
        pos = dy > 0 ? x - bx0 - m : bx1 - m - x;
        neg = dy > 0 ? bx1 - m - x : x - bx0 - m;
    } else {
        /* (0, dx): north when heading east. */
        pos = dx > 0 ? by1 - m - y : y - by0 - m;
        neg = dx > 0 ? y - by0 - m : by1 - m - y;
    }
    s_add_spine (b, at, x, y, dx, dy, spine_len, neg, pos, f);
}

/* One full pass over the preset: every substation, every feeder. */
static void s_build (builder_t *b, uint64_t seed)
{
    const preset_t *ps = b->ps;
    rng_seed64 (&b->rng, seed ^ 0x73796e7468ULL);
    b->n_nodes = b->n_edges = b->n_cust = b->n_feeders = 0;
    for (uint32_t j = 0; j < ps->sub_ny; j++)
        for (uint32_t i = 0; i < ps->sub_nx; i++) {
            double cx0 = ps->x0 + i * ps->cell_w, cy0 = ps->y0 + j * ps->cell_h;
            double sx = cx0 + 0.5 * ps->cell_w + rng_range (&b->rng, -1.0, 1.0) * ps->sub_jitter;
            double sy = cy0 + 0.5 * ps->cell_h + rng_range (&b->rng, -1.0, 1.0) * ps->sub_jitter;
            double bw = ps->cell_w / ps->blk_nx, bh = ps->cell_h / ps->blk_ny;
            uint32_t k = 0;
            for (uint32_t bj = 0; bj < ps->blk_ny; bj++)
                for (uint32_t bi = 0; bi < ps->blk_nx; bi++, k++)
                    s_add_feeder (b, sx, sy, cx0 + bi * bw, cy0 + bj * bh,
                                cx0 + (bi + 1) * bw, cy0 + (bj + 1) * bh, k);
        }
}


/* ---- Sewer layer ------------------------------------------------------ */

/* One pass of the sewer generator; with write false it only counts. */
typedef struct {
    const preset_t *ps;
    area_t *a;               /* the finished power area; its sewer arrays once allocated */
    bool write;
    rng_t rng;
    const uint32_t *next_primary; /* first primary child of each bus, or UINT32_MAX */
    const uint32_t *in_edge;      /* incoming edge of each bus */
    const uint32_t *exposed_bus;  /* SUPPLY_EXPOSED: most exposed bus of each feeder */
    uint64_t exposed_mask;        /* SUPPLY_TRUNK: bit s set when shed s is overhead-fed */
    uint32_t n_nodes, n_conduits, n_vertices, n_pumps;
} sewer_builder_t;

static int s_sign_toward (uint32_t from, uint32_t to)
{
    return to > from ? 1 : (to < from ? -1 : 0);
}

/* Adds the conduit from -> to with 2-4 polyline vertices: the two manholes
 * and up to two bends in between, each a few metres off the straight line
 * (a sewer follows the street, not a ruler). Its length is the polyline's. */
static void s_sewer_conduit (sewer_builder_t *b, uint32_t from, uint32_t to)
{
    uint32_t nv = 2 + rng_below (&b->rng, 3);
    double bend[2] = {rng_range (&b->rng, -SEW_BEND_M, SEW_BEND_M),
                      rng_range (&b->rng, -SEW_BEND_M, SEW_BEND_M)};
    if (b->write) {
        area_t *a = b->a;
        uint32_t c = b->n_conduits, v0 = b->n_vertices;
        double x0 = a->sewer_x[from], y0 = a->sewer_y[from];
        double x1 = a->sewer_x[to], y1 = a->sewer_y[to];
        double d = hypot (x1 - x0, y1 - y0);
        double ux = (x1 - x0) / d, uy = (y1 - y0) / d;
        a->conduit_from[c] = from;
        a->conduit_to[c] = to;
        a->conduit_vert[c] = v0;
        double len = 0, px = x0, py = y0;
        for (uint32_t k = 0; k < nv; k++) {
            double t = (double) k / (nv - 1), x, y;
            if (k == 0 || k == nv - 1) {
                x = k == 0 ? x0 : x1;
                y = k == 0 ? y0 : y1;
            } else {
                /* Perpendicular to the pipe is (-uy, ux). */
                x = x0 + t * (x1 - x0) - uy * bend[k - 1];
                y = y0 + t * (y1 - y0) + ux * bend[k - 1];
            }
            a->vert_x[v0 + k] = x;
            a->vert_y[v0 + k] = y;
            if (k > 0)
                len += hypot (x - px, y - py);
            px = x;
            py = y;
        }
        a->conduit_length[c] = len;
        a->conduit_vert[c + 1] = v0 + nv;
    }
    b->n_conduits++;
    b->n_vertices += nv;
}

/* One sewershed: the rectangle [x0, x0 + w] x [y0, y0 + h] served by one
 * lift station powered from feeder `feeder`'s trunk. Manholes sit on a
 * street lattice; the collection network is a comb - branch sewers along
 * one street direction into a trunk sewer on the pump's street, the trunk
 * into the wet well - so every manhole drains to the pump by one path, and
 * a force main carries the pumped flow from the wet well to an outfall. */
static void s_sewer_shed (sewer_builder_t *b, double x0, double y0, double w, double h,
                        uint32_t feeder, bool overhead_fed)
{
    const preset_t *ps = b->ps;
    const double st = ps->sew_step;
    uint32_t nx = (uint32_t) floor (w / st), ny = (uint32_t) floor (h / st);
    if (nx < 2)
        nx = 2;
    if (ny < 2)
        ny = 2;
    uint32_t base = b->n_nodes;
    bool trunk_along_x = rng_below (&b->rng, 2) == 0;

    /* The pump's bus (see PUMPS_EXPOSED_CITY). Walking the trunk stops at
     * its last bus when it has no overhead span at all. */
    uint32_t bus = b->a->feeder_root[feeder];
    if (ps->pump_supply == SUPPLY_EXPOSED)
        bus = b->exposed_bus[feeder];
    else if (overhead_fed)
        while (b->next_primary[bus] != UINT32_MAX) {
            uint32_t child = b->next_primary[bus];
            bool overhead = b->a->edge_overhead[b->in_edge[child]] != 0;
            bus = child;
            if (overhead)
                break;
        }
    double wx = b->a->node_x[bus], wy = b->a->node_y[bus] + WET_WELL_OFFSET_M;
    /* The wet well takes the place of the lattice manhole nearest to it. */
    double fi = floor ((wx - x0) / st), fj = floor ((wy - y0) / st);
    uint32_t pi = fi < 0 ? 0 : (fi > nx - 1 ? nx - 1 : (uint32_t) fi);
    uint32_t pj = fj < 0 ? 0 : (fj > ny - 1 ? ny - 1 : (uint32_t) fj);

    for (uint32_t j = 0; j < ny; j++)
        for (uint32_t i = 0; i < nx; i++) {
            double jx = rng_range (&b->rng, -SEW_JITTER, SEW_JITTER) * st;
            double jy = rng_range (&b->rng, -SEW_JITTER, SEW_JITTER) * st;
            if (b->write) {
                uint32_t n = base + j * nx + i;
                bool well = i == pi && j == pj;
                b->a->sewer_x[n] = well ? wx : x0 + (i + 0.5) * st + jx;
                b->a->sewer_y[n] = well ? wy : y0 + (j + 0.5) * st + jy;
            }
        }
    uint32_t outfall = base + nx * ny;
    if (b->write) {
        /* The outfall sits half a block diagonally off the wet well,
         * between manholes, where the force main meets the interceptor. */
        b->a->sewer_x[outfall] = wx + 0.5 * st;
        b->a->sewer_y[outfall] = wy + 0.5 * st;
        b->a->pump_node[b->n_pumps] = base + pj * nx + pi;
        b->a->pump_power_node[b->n_pumps] = bus;
    }
    b->n_nodes += nx * ny + 1;
    b->n_pumps++;

    for (uint32_t j = 0; j < ny; j++)
        for (uint32_t i = 0; i < nx; i++) {
            uint32_t di = i, dj = j;
            if (trunk_along_x) {
                if (j != pj)
                    dj = (uint32_t) ((int) j + s_sign_toward (j, pj));
                else if (i != pi)
                    di = (uint32_t) ((int) i + s_sign_toward (i, pi));
            } else {
                if (i != pi)
                    di = (uint32_t) ((int) i + s_sign_toward (i, pi));
                else if (j != pj)
                    dj = (uint32_t) ((int) j + s_sign_toward (j, pj));
            }
            if (di == i && dj == j)
                s_sewer_conduit (b, base + j * nx + i, outfall); /* the force main */
            else
                s_sewer_conduit (b, base + j * nx + i, base + dj * nx + di);
        }
}

/* Every sewershed of the preset: groups of sew_group_x x sew_group_y
 * substation cells, the lift station on a feeder of the group's first
 * substation, the feeder drawn at random among its bays. */
static void s_sewer_build (sewer_builder_t *b, uint64_t seed)
{
    const preset_t *ps = b->ps;
    rng_seed64 (&b->rng, seed ^ 0x7365776572ULL);
    b->n_nodes = b->n_conduits = b->n_vertices = b->n_pumps = 0;
    uint32_t per_sub = ps->blk_nx * ps->blk_ny;
    uint32_t sheds = ((ps->sub_nx + ps->sew_group_x - 1) / ps->sew_group_x)
                     * ((ps->sub_ny + ps->sew_group_y - 1) / ps->sew_group_y);
    /* Which sheds' stations are overhead-fed: distinct, drawn first so
     * that the rest of the layout does not depend on the count. */
    b->exposed_mask = 0;
    for (uint32_t k = 0; k < ps->pumps_exposed && k < sheds && sheds <= 64; k++) {
        uint32_t pick;
        do
            pick = rng_below (&b->rng, sheds);
        while (b->exposed_mask & (1ULL << pick));
        b->exposed_mask |= 1ULL << pick;
    }
    uint32_t shed = 0;
    for (uint32_t j = 0; j < ps->sub_ny; j += ps->sew_group_y)
        for (uint32_t i = 0; i < ps->sub_nx; i += ps->sew_group_x) {
            uint32_t gx = ps->sub_nx - i < ps->sew_group_x ? ps->sub_nx - i : ps->sew_group_x;
            uint32_t gy = ps->sub_ny - j < ps->sew_group_y ? ps->sub_ny - j : ps->sew_group_y;
            uint32_t feeder = (j * ps->sub_nx + i) * per_sub + rng_below (&b->rng, per_sub);
            s_sewer_shed (b, ps->x0 + i * ps->cell_w, ps->y0 + j * ps->cell_h,
                        gx * ps->cell_w, gy * ps->cell_h, feeder,
                        (b->exposed_mask >> shed) & 1);
            shed++;
        }
}

/* Adds the sewer layer to a finished power area: a counting pass, one
 * allocation, a writing pass with the identically seeded generator. */
static int s_add_sewer (area_t *area, const preset_t *ps, uint64_t seed)
{
    size_t nn = area->n_nodes ? area->n_nodes : 1;
    int rc = -1;
    uint32_t *next = malloc (nn * sizeof *next);
    uint32_t *in = malloc (nn * sizeof *in);
    double *oh_len = calloc (nn, sizeof *oh_len);
    uint32_t *exposed = calloc (area->n_feeders ? area->n_feeders : 1, sizeof *exposed);
    if (!next || !in || !oh_len || !exposed)
        goto done;
    for (uint32_t n = 0; n < area->n_nodes; n++)
        next[n] = in[n] = UINT32_MAX;
    for (uint32_t f = 0; f < area->n_feeders; f++)
        exposed[f] = area->feeder_root[f];
    /* Edges are stored in construction order, which is topological (a
     * span is added after the one feeding it): a bus's first primary child
     * continues the trunk the way it was laid out from the root, and the
     * overhead length of a bus's supply path is its parent's plus its own
     * span in one sweep. */
    for (uint32_t e = 0; e < area->n_edges; e++) {
        uint32_t from = area->edge_from[e], to = area->edge_to[e];
        in[to] = e;
        if (area->edge_kind[e] == KIND_PRIMARY && next[from] == UINT32_MAX)
            next[from] = to;
        oh_len[to] = oh_len[from] + (area->edge_overhead[e] ? area->edge_length[e] : 0.0);
        uint32_t f = area->edge_feeder[e];
        if (area->edge_kind[e] <= KIND_LATERAL && oh_len[to] > oh_len[exposed[f]])
            exposed[f] = to;
    }
    sewer_builder_t b = {.ps = ps, .a = area, .write = false, .next_primary = next,
                         .in_edge = in, .exposed_bus = exposed};
    s_sewer_build (&b, seed);
    if (area_add_sewer (area, b.n_nodes, b.n_conduits, b.n_vertices, b.n_pumps) != 0)
        goto done;
    b.write = true;
    s_sewer_build (&b, seed);
    rc = 0;
done:
    free (next);
    free (in);
    free (oh_len);
    free (exposed);
    return rc;
}

static const preset_t *s_find_preset (const char *name)
{
    for (uint32_t i = 0; name && i < PRESET_COUNT; i++)
        if (strcmp (name, s_presets[i].name) == 0)
            return &s_presets[i];
    return NULL;
}

int synth_area_name (const char *preset, uint64_t seed, char *buf, size_t len)
{
    int n = snprintf (buf, len, "synthetic-%s-%llu", preset ? preset : "",
                      (unsigned long long) seed);
    return n >= 0 && (size_t) n < len ? 0 : -1;
}

area_t *synth_area (const char *preset, uint64_t seed, char *err, size_t err_len)
{
    const preset_t *ps = s_find_preset (preset);
    if (!ps) {
        char known[128] = "";
        for (uint32_t i = 0; i < PRESET_COUNT; i++) {
            strncat (known, i ? ", " : "", sizeof known - strlen (known) - 1);
            strncat (known, s_presets[i].name, sizeof known - strlen (known) - 1);
        }
        err_set (err, err_len, "synthetic area: unknown preset \"%s\" (known: %s)",
                 preset ? preset : "(null)", known);
        return NULL;
    }

    builder_t b = {.ps = ps, .min_x = INFINITY, .min_y = INFINITY,
                   .max_x = -INFINITY, .max_y = -INFINITY};
    area_t *area = NULL;
    double w = ps->sub_nx * ps->cell_w, h = ps->sub_ny * ps->cell_h;
    rng_t vr;
    rng_seed64 (&vr, seed ^ 0x766567ULL);
    if (s_field_init (&b.veg_coarse, ps->x0, ps->y0, w, h, VEG_COARSE_M, &vr) != 0 ||
        s_field_init (&b.veg_fine, ps->x0, ps->y0, w, h, VEG_FINE_M, &vr) != 0)
        goto oom;

    s_build (&b, seed); /* counting pass */

    double px0 = floor (b.min_x / PATCH_SIZE_M) * PATCH_SIZE_M;
    double py0 = floor (b.min_y / PATCH_SIZE_M) * PATCH_SIZE_M;
    uint32_t pnx = (uint32_t) floor ((b.max_x - px0) / PATCH_SIZE_M) + 1;
    uint32_t pny = (uint32_t) floor ((b.max_y - py0) / PATCH_SIZE_M) + 1;

    area = area_new (b.n_nodes, b.n_edges, b.n_feeders, b.n_cust, pnx * pny, ps->n_depots);
    if (!area)
        goto oom;
    synth_area_name (ps->name, seed, area->name, sizeof area->name);
    area->srid = 32617;
    b.area = area;
    rng_seed64 (&b.attr, seed ^ 0x61747472ULL);
    s_build (&b, seed); /* writing pass */

    for (uint32_t py = 0; py < pny; py++)
        for (uint32_t px = 0; px < pnx; px++) {
            double *box = area->patch_box + 4 * ((size_t) py * pnx + px);
            box[0] = px0 + px * PATCH_SIZE_M;
            box[1] = py0 + py * PATCH_SIZE_M;
            box[2] = box[0] + PATCH_SIZE_M;
            box[3] = box[1] + PATCH_SIZE_M;
        }
    for (uint32_t e = 0; e < area->n_edges; e++) {
        double mx = 0.5 * (area->node_x[area->edge_from[e]] + area->node_x[area->edge_to[e]]);
        double my = 0.5 * (area->node_y[area->edge_from[e]] + area->node_y[area->edge_to[e]]);
        uint32_t ix = (uint32_t) floor ((mx - px0) / PATCH_SIZE_M);
        uint32_t iy = (uint32_t) floor ((my - py0) / PATCH_SIZE_M);
        area->edge_patch[e] = iy * pnx + ix;
    }
    for (uint32_t d = 0; d < ps->n_depots; d++) {
        area->depot_x[d] = ps->x0 + ps->depot_f[d][0] * w;
        area->depot_y[d] = ps->y0 + ps->depot_f[d][1] * h;
    }
    if (s_add_sewer (area, ps, seed) != 0)
        goto oom;
    free (b.veg_coarse.v);
    free (b.veg_fine.v);
    return area;
oom:
    free (b.veg_coarse.v);
    free (b.veg_fine.v);
    area_destroy (&area);
    err_set (err, err_len, "synthetic area: out of memory building preset \"%s\"", ps->name);
    return NULL;
}
