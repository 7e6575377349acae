/*
 * storms.c - the five bundled wind events and the shared event rules (see
 * storms.h).
 *
 * A bundled event is a gust front: a straight line crossing the area along
 * a compass heading at constant speed. The hourly gust at a patch centre is
 *
 *   g = background + A * life(h) * front(s) * swath(w) * (1 + tex * n)
 *
 * where s is how far (in hours of travel) the front line has passed the
 * patch, front(s) rises ahead of the line and decays behind it with
 * separate time scales (a squall line is sharp, a synoptic front keeps
 * gusting for hours behind its line), life(h) is the storm's intensity life
 * cycle, swath(w) narrows a convective event to a band across the track, n
 * is smooth noise in the frame moving with the front (gust cells), and the
 * background is a diurnal cycle with its own smooth noise (5-15 m/s). The
 * geometry is measured from the centre of the area's patches, so the same
 * event passes over the tiny test area and the city at the same hours.
 */
#include "storms.h"
#include "errmsg.h"
#include "restore.h"
#include "rng.h"
#include "utc.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct {
    const char *name;
    int year, month, day, hour; /* UTC start of the weather window */
    uint32_t n_hours;
    double heading_deg;  /* compass direction the front moves towards */
    double speed_kmh;
    double t_pass_h;     /* hour the front line crosses the area centre */
    double amp;          /* gust excess on the line at full strength, m/s */
    double lead_h;       /* e-folding time of the rise ahead of the line */
    double trail_h;      /* e-folding time of the decay behind it */
    double life_peak_h;  /* hour of full strength */
    double life_rise_h, life_decay_h; /* gaussian widths before / after */
    double swath_km;     /* half-width of a convective swath; 0 = none */
    double swath_off_km; /* its offset to the right of the track */
    double cell_km;      /* size of gust cells along the front */
    double texture;      /* relative amplitude of the gust cells */
    double bg_mean;      /* mean background gust, m/s */
} storm_t;

/* Dates follow the paper's retained events where it names them (March 3
 * and 25, August 24 2023, October 31 2024) plus a spring gale; the fields
 * are synthetic, not reconstructions of those days. */
static const storm_t s_storms[] = {
    {
        /* Strong synoptic cold front from the west-south-west with long
         * post-frontal gusting. */
        .name = "2023-03-03-front", .year = 2023, .month = 3, .day = 3, .hour = 15,
        .n_hours = 30, .heading_deg = 70.0, .speed_kmh = 55.0, .t_pass_h = 9.0,
        .amp = 26.0, .lead_h = 0.5, .trail_h = 5.0,
        .life_peak_h = 9.0, .life_rise_h = 5.0, .life_decay_h = 9.0,
        .swath_km = 0.0, .swath_off_km = 0.0, .cell_km = 12.0, .texture = 0.12,
        .bg_mean = 8.0,
    },
    {
        /* Fast spring squall line from the south-west, short and sharp. */
        .name = "2023-03-25-squall", .year = 2023, .month = 3, .day = 25, .hour = 18,
        .n_hours = 20, .heading_deg = 50.0, .speed_kmh = 65.0, .t_pass_h = 7.0,
        .amp = 23.0, .lead_h = 0.3, .trail_h = 2.0,
        .life_peak_h = 7.0, .life_rise_h = 3.0, .life_decay_h = 4.0,
        .swath_km = 0.0, .swath_off_km = 0.0, .cell_km = 8.0, .texture = 0.15,
        .bg_mean = 8.0,
    },
    {
        /* Summer derecho-like bow echo from the west: the strongest gusts,
         * confined to a swath about 15 km wide just south of the centre. */
        .name = "2023-08-24-derecho", .year = 2023, .month = 8, .day = 24, .hour = 20,
        .n_hours = 14, .heading_deg = 100.0, .speed_kmh = 60.0, .t_pass_h = 4.4,
        .amp = 34.0, .lead_h = 0.5, .trail_h = 1.5,
        .life_peak_h = 4.5, .life_rise_h = 2.0, .life_decay_h = 3.0,
        .swath_km = 7.0, .swath_off_km = 1.0, .cell_km = 5.0, .texture = 0.20,
        .bg_mean = 7.0,
    },
    {
        /* Autumn cold front, moderate, slow. */
        .name = "2024-10-31-front", .year = 2024, .month = 10, .day = 31, .hour = 10,
        .n_hours = 24, .heading_deg = 80.0, .speed_kmh = 45.0, .t_pass_h = 10.0,
        .amp = 13.0, .lead_h = 0.5, .trail_h = 4.0,
        .life_peak_h = 11.0, .life_rise_h = 5.0, .life_decay_h = 7.0,
        .swath_km = 0.0, .swath_off_km = 0.0, .cell_km = 12.0, .texture = 0.12,
        .bg_mean = 8.0,
    },
    {
        /* Mild, long warm-sector gale from the south-south-west. */
        .name = "2024-04-02-gale", .year = 2024, .month = 4, .day = 2, .hour = 6,
        .n_hours = 36, .heading_deg = 35.0, .speed_kmh = 35.0, .t_pass_h = 14.0,
        .amp = 10.0, .lead_h = 3.0, .trail_h = 8.0,
        .life_peak_h = 16.0, .life_rise_h = 8.0, .life_decay_h = 10.0,
        .swath_km = 0.0, .swath_off_km = 0.0, .cell_km = 15.0, .texture = 0.10,
        .bg_mean = 8.5,
    },
};
#define STORM_COUNT ((uint32_t) (sizeof s_storms / sizeof s_storms[0]))

/* Detroit local standard time (UTC-5) for the diurnal cycle. */
#define LOCAL_UTC_OFFSET_H (-5)
/* Background: diurnal amplitude (peak mid-afternoon) and noise, m/s. */
#define BG_DIURNAL 2.0
#define BG_NOISE 1.5
#define BG_CELL_KM 20.0
/* Time step of the noise lattices: cells evolve over a few hours. */
#define NOISE_STEP_H 3.0

uint32_t storms_count (void)
{
    return STORM_COUNT;
}

const char *storms_name (uint32_t i)
{
    return i < STORM_COUNT ? s_storms[i].name : NULL;
}

int storms_find (const char *name)
{
    for (uint32_t i = 0; name && i < STORM_COUNT; i++)
        if (strcmp (name, s_storms[i].name) == 0)
            return (int) i;
    return -1;
}

const char *storms_strongest (void)
{
    /* The catalogue lists the strongest event (highest peak gust and the
     * most widespread damage) first; test_storms checks it on the city. */
    return s_storms[0].name;
}

/* Value in [-1, 1] at an integer lattice point of a keyed noise field. */
static double s_lattice (uint64_t key, int64_t i, int64_t j, int64_t k)
{
    rng_t r;
    rng_seed64 (&r, key ^ ((uint64_t) i * 0x9e3779b97f4a7c15ULL)
                    ^ ((uint64_t) j * 0xc2b2ae3d27d4eb4fULL)
                    ^ ((uint64_t) k * 0x165667b19e3779f9ULL));
    return 2.0 * rng_uniform (&r) - 1.0;
}

static double s_smooth (double t)
{
    return t * t * (3.0 - 2.0 * t);
}

/* Smooth value noise in (x, y, t), lattice spacing (cell, cell, step). */
static double s_noise3 (uint64_t key, double x, double y, double t, double cell, double step)
{
    double gx = x / cell, gy = y / cell, gt = t / step;
    double fx = floor (gx), fy = floor (gy), ft = floor (gt);
    double tx = s_smooth (gx - fx), ty = s_smooth (gy - fy), tt = s_smooth (gt - ft);
    int64_t ix = (int64_t) fx, iy = (int64_t) fy, it = (int64_t) ft;
    double v[2];
    for (int dt = 0; dt < 2; dt++) {
        double a = s_lattice (key, ix, iy, it + dt), b = s_lattice (key, ix + 1, iy, it + dt);
        double c = s_lattice (key, ix, iy + 1, it + dt), d = s_lattice (key, ix + 1, iy + 1, it + dt);
        double ab = a + (b - a) * tx, cd = c + (d - c) * tx;
        v[dt] = ab + (cd - ab) * ty;
    }
    return v[0] + (v[1] - v[0]) * tt;
}

int storms_event (const char *name, const area_t *area, event_t *out,
                  char *err, size_t err_len)
{
    int idx = storms_find (name);
    if (idx < 0) {
        char known[256] = "";
        for (uint32_t i = 0; i < STORM_COUNT; i++) {
            strncat (known, i ? ", " : "", sizeof known - strlen (known) - 1);
            strncat (known, s_storms[i].name, sizeof known - strlen (known) - 1);
        }
        return err_fail (err, err_len,
                         "unknown event \"%s\" (known: %s)", name ? name : "(null)", known);
    }
    if (!area || area->n_patches == 0)
        return err_fail (err, err_len, "event \"%s\": the area has no weather patches", name);
    const storm_t *st = &s_storms[idx];
    memset (out, 0, sizeof *out);
    if (event_alloc (out, st->n_hours, area->n_patches, 0) != 0)
        return err_fail (err, err_len, "event \"%s\": out of memory for %u x %u gusts",
                         name, st->n_hours, area->n_patches);
    snprintf (out->name, sizeof out->name, "%s", st->name);
    /* utc.h's calendar, so start times do not depend on the local time zone. */
    out->start_unix = utc_days_from_civil (st->year, st->month, st->day) * 86400 +
                      (int64_t) st->hour * 3600;

    /* Centre of the patches' extent: the storm geometry's origin. */
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t p = 0; p < area->n_patches; p++) {
        const double *b = area->patch_box + 4 * (size_t) p;
        x0 = fmin (x0, b[0]);
        y0 = fmin (y0, b[1]);
        x1 = fmax (x1, b[2]);
        y1 = fmax (y1, b[3]);
    }
    double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    double th = st->heading_deg * M_PI / 180.0;
    double ux = sin (th), uy = cos (th); /* along the track (east, north) */
    uint64_t key = rng_hash_str (st->name);
    uint64_t bg_key = key ^ 0x6267ULL;

    for (uint32_t p = 0; p < area->n_patches; p++) {
        const double *b = area->patch_box + 4 * (size_t) p;
        double dx = (0.5 * (b[0] + b[2]) - cx) / 1000.0;
        double dy = (0.5 * (b[1] + b[3]) - cy) / 1000.0;
        double u = dx * ux + dy * uy;  /* km along the track */
        double w = dx * uy - dy * ux;  /* km to the right of the track */
        double swath = 1.0;
        if (st->swath_km > 0) {
            double z = (w - st->swath_off_km) / st->swath_km;
            swath = 0.25 + 0.75 * exp (-0.5 * z * z);
        }
        for (uint32_t h = 0; h < st->n_hours; h++) {
            /* Hours since the line passed this patch (negative: ahead). */
            double s = (double) h - st->t_pass_h - u / st->speed_kmh;
            double front = s < 0 ? exp (s / st->lead_h) : exp (-s / st->trail_h);
            double lw = h < st->life_peak_h ? st->life_rise_h : st->life_decay_h;
            double lz = ((double) h - st->life_peak_h) / lw;
            double life = exp (-0.5 * lz * lz);
            /* Gust cells ride with the front. */
            double cell = s_noise3 (key, u - st->speed_kmh * h, w, h, st->cell_km, NOISE_STEP_H);
            double local_h = fmod (st->hour + (double) h + LOCAL_UTC_OFFSET_H + 48.0, 24.0);
            double bg = st->bg_mean + BG_DIURNAL * sin (2.0 * M_PI * (local_h - 9.0) / 24.0) +
                        BG_NOISE * s_noise3 (bg_key, dx, dy, h, BG_CELL_KM, NOISE_STEP_H);
            double g = bg + st->amp * life * front * swath * (1.0 + st->texture * cell);
            out->gust[(size_t) h * area->n_patches + p] = (float) fmax (0.5, g);
        }
    }
    return 0;
}

static int s_cmp_float (const void *a, const void *b)
{
    float x = *(const float *) a, y = *(const float *) b;
    return (x > y) - (x < y);
}

int storms_wind_typed (const event_t *ev)
{
    if (!ev || !ev->gust || ev->n_patches == 0 || ev->n_hours == 0)
        return 0;
    float *v = malloc (ev->n_patches * sizeof *v);
    if (!v)
        return 0;
    uint32_t hits = 0;
    for (uint32_t h = 0; h < ev->n_hours; h++) {
        memcpy (v, ev->gust + (size_t) h * ev->n_patches, ev->n_patches * sizeof *v);
        qsort (v, ev->n_patches, sizeof *v, s_cmp_float);
        /* percentile_cont(0.95): linear between the order statistics. */
        double pos = 0.95 * (ev->n_patches - 1);
        uint32_t lo = (uint32_t) floor (pos);
        uint32_t hi = lo + 1 < ev->n_patches ? lo + 1 : lo;
        double p95 = v[lo] + (pos - lo) * ((double) v[hi] - v[lo]);
        double max = v[ev->n_patches - 1];
        if (p95 >= 17.0 || max >= 22.0)
            hits++;
    }
    free (v);
    return hits >= 2;
}

int storms_hazard_end (const event_t *ev, double safety_gust)
{
    if (!ev || !ev->gust)
        return 0;
    /* One rule for the whole project: the engine's restore_hazard_end, fed
     * the spatial maximum of each hour. */
    float *hour_max = malloc ((ev->n_hours ? ev->n_hours : 1) * sizeof *hour_max);
    if (!hour_max)
        return -1;
    for (uint32_t h = 0; h < ev->n_hours; h++) {
        const float *row = ev->gust + (size_t) h * ev->n_patches;
        float m = 0.0f;
        for (uint32_t p = 0; p < ev->n_patches; p++)
            if (row[p] > m)
                m = row[p];
        hour_max[h] = m;
    }
    int end = (int) restore_hazard_end (hour_max, ev->n_hours, safety_gust);
    free (hour_max);
    return end;
}

int event_copy (event_t *dst, const event_t *src)
{
    memset (dst, 0, sizeof *dst);
    if (event_alloc (dst, src->n_hours, src->n_patches, src->n_observed) != 0)
        return -1;
    memcpy (dst->name, src->name, sizeof dst->name);
    dst->start_unix = src->start_unix;
    if (dst->gust)
        memcpy (dst->gust, src->gust, (size_t) src->n_hours * src->n_patches * sizeof *dst->gust);
    if (dst->observed)
        memcpy (dst->observed, src->observed, (size_t) src->n_observed * sizeof *dst->observed);
    return 0;
}
