/*
 * weather.c - GRIB2 (eccodes) and CSV weather importers producing an event's
 * hourly patch gust series (see weather.h).
 *
 * The GRIB path works in three steps:
 *   1. the grid geometry of the first usable message becomes a cell map:
 *      the grid points near the area (a lat/lon box around the area's
 *      bounding box plus a two-cell margin, so HRRR's 1.9 M points are
 *      iterated once but only a few hundred are projected), projected with
 *      PROJ into the area's CRS, each standing for an axis-aligned cell of
 *      the grid spacing measured there, and per patch the list of cells and
 *      overlap-area weights (or the one nearest cell);
 *   2. every message of the field inside the window contributes the values
 *      of those cells only, for its hour;
 *   3. per hour, cell values (for WIND10 the speed from U and V) are reduced
 *      to patch values with the weights.
 */
#include "weather.h"
#include "errmsg.h"
#include "fileio.h"
#include "crs.h"
#include "utc.h"
#include "vec.h"

#include <eccodes.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* Roles a message can play for the asked field. */
enum { ROLE_NONE = 0, ROLE_MAIN = 1, ROLE_V = 2 };

const char *weather_field_name (int field)
{
    switch (field) {
    case WEATHER_GUST: return "gust";
    case WEATHER_WIND10: return "wind10";
    case WEATHER_NAMED: return "named";
    default: return NULL;
    }
}

int weather_field_from_name (const char *name)
{
    if (!name)
        return -1;
    if (strcmp (name, "gust") == 0)
        return WEATHER_GUST;
    if (strcmp (name, "wind10") == 0)
        return WEATHER_WIND10;
    return -1;
}

/* How the field is called in messages, for error texts. */
static const char *s_field_label (weather_field_t field, const char *short_name)
{
    switch (field) {
    case WEATHER_GUST: return "GUST (shortName gust / i10fg, paramId 260065)";
    case WEATHER_WIND10: return "WIND10 (10u / 10v)";
    default: return short_name;
    }
}

static void s_get_str (codes_handle *h, const char *key, char *buf, size_t len)
{
    size_t n = len;
    if (codes_get_string (h, key, buf, &n) != 0)
        buf[0] = '\0';
}

static long s_get_long (codes_handle *h, const char *key, long dflt)
{
    long v;
    return codes_get_long (h, key, &v) == 0 ? v : dflt;
}

/* Which part of the asked field message h is, if any. */
static int s_msg_role (codes_handle *h, weather_field_t field, const char *short_name)
{
    char sn[64];
    s_get_str (h, "shortName", sn, sizeof sn);
    if (field == WEATHER_NAMED)
        return short_name && strcmp (sn, short_name) == 0 ? ROLE_MAIN : ROLE_NONE;
    if (field == WEATHER_GUST) {
        if (strcmp (sn, "gust") == 0 || strcmp (sn, "i10fg") == 0)
            return ROLE_MAIN;
        return s_get_long (h, "paramId", -1) == 260065 ? ROLE_MAIN : ROLE_NONE;
    }
    if (strcmp (sn, "10u") == 0)
        return ROLE_MAIN;
    if (strcmp (sn, "10v") == 0)
        return ROLE_V;
    if (strcmp (sn, "u") == 0 || strcmp (sn, "v") == 0) {
        char tl[64];
        s_get_str (h, "typeOfLevel", tl, sizeof tl);
        if (strcmp (tl, "heightAboveGround") == 0 && s_get_long (h, "level", -1) == 10)
            return sn[0] == 'u' ? ROLE_MAIN : ROLE_V;
    }
    return ROLE_NONE;
}

/* Valid time of a message in unix seconds (UTC): validityDate YYYYMMDD and
 * validityTime HHMM. -1 when either is missing or not a valid time. */
static int s_msg_valid_time (codes_handle *h, int64_t *t)
{
    long d, hm;
    if (codes_get_long (h, "validityDate", &d) != 0 || codes_get_long (h, "validityTime", &hm) != 0)
        return -1;
    return utc_from_civil ((int) (d / 10000), (int) (d / 100 % 100), (int) (d % 100),
                           (int) (hm / 100), (int) (hm % 100), 0, t);
}

/* ---- the cell map ----------------------------------------------------- */

typedef struct {
    size_t n_points;       /* points of the grid (values per message) */
    char md5[64];          /* md5GridSection of the grid */
    double cell_w, cell_h; /* cell size in the area's CRS, metres */
    uint32_t n_cells;      /* grid points kept near the area */
    int *cell_index;       /* their index in the message's values, ascending */
    double *cell_x, *cell_y;
    uint32_t n_patches;
    uint32_t *p_off;       /* n_patches + 1 offsets into p_cell / p_w */
    uint32_t *p_cell;
    double *p_w;
} gmap_t;

static void s_gmap_free (gmap_t *m)
{
    free (m->cell_index);
    free (m->cell_x);
    free (m->cell_y);
    free (m->p_off);
    free (m->p_cell);
    free (m->p_w);
    memset (m, 0, sizeof *m);
}

static double s_norm_lon (double lon)
{
    double l = fmod (lon + 180.0, 360.0);
    if (l < 0)
        l += 360.0;
    return l - 180.0;
}

/* Position of grid index k among the kept cells, or -1. */
static long s_cell_find (const gmap_t *m, long k)
{
    long lo = 0, hi = (long) m->n_cells - 1;
    while (lo <= hi) {
        long mid = (lo + hi) / 2;
        if (m->cell_index[mid] == k)
            return mid;
        if (m->cell_index[mid] < k)
            lo = mid + 1;
        else
            hi = mid - 1;
    }
    return -1;
}

/* A first guess of the grid spacing in metres, only to size the margin of
 * the lat/lon pre-filter (generous on purpose). */
static double s_spacing_guess (codes_handle *h)
{
    double dx, dy;
    if (codes_get_double (h, "DxInMetres", &dx) == 0 && codes_get_double (h, "DyInMetres", &dy) == 0 &&
        dx > 0 && dy > 0)
        return fmax (dx, dy);
    double di, dj;
    if (codes_get_double (h, "iDirectionIncrementInDegrees", &di) == 0 &&
        codes_get_double (h, "jDirectionIncrementInDegrees", &dj) == 0 && di > 0 && dj > 0 &&
        di < 360 && dj < 180)
        return fmax (di, dj) * 111195.0;
    return 100000.0;
}

/* The cell size: the distance in the area's CRS from the kept point nearest
 * the area's centre to its neighbours along i and along j. Grids without a
 * row structure (reduced grids) use the distance to the nearest kept point
 * for both. */
static int s_gmap_spacing (gmap_t *m, codes_handle *h, double cx, double cy, const char *where,
                         char *err, size_t err_len)
{
    uint32_t c0 = 0;
    double best = INFINITY;
    for (uint32_t c = 0; c < m->n_cells; c++) {
        double d = hypot (m->cell_x[c] - cx, m->cell_y[c] - cy);
        if (d < best) {
            best = d;
            c0 = c;
        }
    }
    long ni = s_get_long (h, "Ni", -1), nj = s_get_long (h, "Nj", -1);
    long jcons = s_get_long (h, "jPointsAreConsecutive", 0);
    long k = m->cell_index[c0];
    long ki = -1, kj = -1;
    if (ni > 1 && nj > 1 && ni != CODES_MISSING_LONG && nj != CODES_MISSING_LONG &&
        (size_t) (ni * nj) == m->n_points) {
        long i = jcons ? k / nj : k % ni, j = jcons ? k % nj : k / ni;
        long si = jcons ? nj : 1, sj = jcons ? 1 : ni;
        ki = s_cell_find (m, i + 1 < ni ? k + si : k - si);
        kj = s_cell_find (m, j + 1 < nj ? k + sj : k - sj);
    }
    if (ki >= 0 && kj >= 0) {
        m->cell_w = hypot (m->cell_x[ki] - m->cell_x[c0], m->cell_y[ki] - m->cell_y[c0]);
        m->cell_h = hypot (m->cell_x[kj] - m->cell_x[c0], m->cell_y[kj] - m->cell_y[c0]);
    } else {
        double dmin = INFINITY;
        for (uint32_t c = 0; c < m->n_cells; c++)
            if (c != c0)
                dmin = fmin (dmin, hypot (m->cell_x[c] - m->cell_x[c0], m->cell_y[c] - m->cell_y[c0]));
        m->cell_w = m->cell_h = dmin;
    }
    if (!(m->cell_w > 0) || !(m->cell_h > 0) || !isfinite (m->cell_w) || !isfinite (m->cell_h)) {
        err_set (err, err_len, "%s: cannot derive the grid spacing near the area", where);
        return -1;
    }
    return 0;
}

/* The weights of each patch (see weather.h): overlap areas of the cells
 * overlapping it, or weight 1 on the nearest cell. */
static int s_gmap_weights (gmap_t *m, const area_t *area, const char *where, char *err, size_t err_len)
{
    double hw = m->cell_w / 2, hh = m->cell_h / 2, cell_area = m->cell_w * m->cell_h;
    size_t cap_cell = 0, cap_w = 0, len = 0, first = (size_t) area->n_patches * 4 + 16;
    m->n_patches = area->n_patches;
    m->p_off = calloc ((size_t) area->n_patches + 1, sizeof *m->p_off);
    if (!m->p_off || VEC_RESERVE (m->p_cell, cap_cell, first) != 0
        || VEC_RESERVE (m->p_w, cap_w, first) != 0)
        goto oom;
    for (uint32_t p = 0; p < area->n_patches; p++) {
        const double *b = area->patch_box + (size_t) p * 4;
        double area_p = (b[2] - b[0]) * (b[3] - b[1]);
        size_t start = len;
        bool centre_inside = false;
        double wsum = 0;
        if (area_p >= cell_area) {
            for (uint32_t c = 0; c < m->n_cells; c++) {
                double ox = fmin (b[2], m->cell_x[c] + hw) - fmax (b[0], m->cell_x[c] - hw);
                double oy = fmin (b[3], m->cell_y[c] + hh) - fmax (b[1], m->cell_y[c] - hh);
                if (ox <= 0 || oy <= 0)
                    continue;
                if (VEC_RESERVE (m->p_cell, cap_cell, len + 1) != 0
                    || VEC_RESERVE (m->p_w, cap_w, len + 1) != 0)
                    goto oom;
                m->p_cell[len] = c;
                m->p_w[len] = ox * oy;
                wsum += ox * oy;
                len++;
                if (m->cell_x[c] >= b[0] && m->cell_x[c] < b[2] && m->cell_y[c] >= b[1] &&
                    m->cell_y[c] < b[3])
                    centre_inside = true;
            }
        }
        if (centre_inside && wsum < 0.5 * area_p) {
            err_set (err, err_len, "%s: patch %u is not covered by the grid (only %.0f %% of it)",
                     where, p, 100.0 * wsum / area_p);
            return -1;
        }
        if (!centre_inside) {
            len = start;
            double px = (b[0] + b[2]) / 2, py = (b[1] + b[3]) / 2, best = INFINITY;
            uint32_t cbest = 0;
            for (uint32_t c = 0; c < m->n_cells; c++) {
                double d = hypot (m->cell_x[c] - px, m->cell_y[c] - py);
                if (d < best) {
                    best = d;
                    cbest = c;
                }
            }
            if (!(best <= fmax (m->cell_w, m->cell_h))) {
                err_set (err, err_len, "%s: patch %u lies outside the grid", where, p);
                return -1;
            }
            if (VEC_RESERVE (m->p_cell, cap_cell, len + 1) != 0
                || VEC_RESERVE (m->p_w, cap_w, len + 1) != 0)
                goto oom;
            m->p_cell[len] = cbest;
            m->p_w[len] = 1.0;
            len++;
        }
        m->p_off[p + 1] = (uint32_t) len;
    }
    return 0;
oom:
    err_set (err, err_len, "out of memory");
    return -1;
}

/* A lon/lat box (degrees) and a box in the area's CRS (metres). */
typedef struct {
    double x0, y0, x1, y1;
} box_t;

/* The area's bounding box, widened by margin on every side. */
static box_t s_area_box (const area_t *area, double margin)
{
    box_t b = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    for (uint32_t p = 0; p < area->n_patches; p++) {
        const double *pb = area->patch_box + (size_t) p * 4;
        b.x0 = fmin (b.x0, pb[0]);
        b.y0 = fmin (b.y0, pb[1]);
        b.x1 = fmax (b.x1, pb[2]);
        b.y1 = fmax (b.y1, pb[3]);
    }
    b.x0 -= margin;
    b.y0 -= margin;
    b.x1 += margin;
    b.y1 += margin;
    return b;
}

/* The lon/lat extent of box bx (lon in x, lat in y) from its densified
 * boundary: the box's image is not a box, but for a projected area its
 * extremes lie on the boundary. 0 / -1 when a point cannot be converted. */
static int s_lonlat_extent (const crs_t *x, box_t bx, box_t *ll)
{
    *ll = (box_t){INFINITY, INFINITY, -INFINITY, -INFINITY};
    const int nseg = 32;
    for (int s = 0; s <= nseg; s++) {
        double t = (double) s / nseg;
        double px[4] = {bx.x0 + t * (bx.x1 - bx.x0), bx.x1, bx.x1 - t * (bx.x1 - bx.x0), bx.x0};
        double py[4] = {bx.y0, bx.y0 + t * (bx.y1 - bx.y0), bx.y1, bx.y1 - t * (bx.y1 - bx.y0)};
        for (int e = 0; e < 4; e++) {
            double lo, la;
            if (!crs_inv (x, px[e], py[e], &lo, &la))
                return -1;
            ll->y0 = fmin (ll->y0, la);
            ll->y1 = fmax (ll->y1, la);
            ll->x0 = fmin (ll->x0, s_norm_lon (lo));
            ll->x1 = fmax (ll->x1, s_norm_lon (lo));
        }
    }
    return 0;
}

/* The grid points of message h inside the lon/lat box ll: their indexes in
 * m->cell_index (m->n_cells of them) and their positions in *lat_p and
 * *lon_p (the caller frees both, also on error). 0 / -1. */
static int s_gmap_candidates (gmap_t *m, codes_handle *h, box_t ll, double **lat_p,
                              double **lon_p, const char *where, char *err, size_t err_len)
{
    int ecode = 0;
    codes_iterator *it = codes_grib_iterator_new (h, 0, &ecode);
    if (!it) {
        char gt[64];
        s_get_str (h, "gridType", gt, sizeof gt);
        return err_fail (err, err_len, "%s: cannot iterate over grid type %s: %s", where, gt,
                         codes_get_error_message (ecode));
    }
    size_t cap_i = 0, cap_la = 0, cap_lo = 0, k = 0;
    double la, lo, v;
    while (codes_grib_iterator_next (it, &la, &lo, &v)) {
        lo = s_norm_lon (lo);
        if (la >= ll.y0 && la <= ll.y1 && lo >= ll.x0 && lo <= ll.x1) {
            size_t need = (size_t) m->n_cells + 1;
            if (VEC_RESERVE (m->cell_index, cap_i, need) != 0
                || VEC_RESERVE (*lat_p, cap_la, need) != 0
                || VEC_RESERVE (*lon_p, cap_lo, need) != 0) {
                codes_grib_iterator_delete (it);
                return err_fail (err, err_len, "out of memory");
            }
            m->cell_index[m->n_cells] = (int) k;
            (*lat_p)[m->n_cells] = la;
            (*lon_p)[m->n_cells] = lo;
            m->n_cells++;
        }
        k++;
    }
    codes_grib_iterator_delete (it);
    if (k != m->n_points)
        return err_fail (err, err_len, "%s: grid iteration gave %zu points for %zu values", where,
                         k, m->n_points);
    return 0;
}

/* Projects the candidates into the area's CRS and keeps those within the
 * widened box bx (cell_x, cell_y; n_cells shrinks to them). 0 / -1. */
static int s_gmap_project (gmap_t *m, const crs_t *x, const double *lat, const double *lon,
                           box_t bx, const char *where, char *err, size_t err_len)
{
    m->cell_x = malloc ((m->n_cells ? m->n_cells : 1) * sizeof *m->cell_x);
    m->cell_y = malloc ((m->n_cells ? m->n_cells : 1) * sizeof *m->cell_y);
    if (!m->cell_x || !m->cell_y)
        return err_fail (err, err_len, "out of memory");
    uint32_t kept = 0;
    for (uint32_t c = 0; c < m->n_cells; c++) {
        double px, py;
        if (!crs_fwd (x, lon[c], lat[c], &px, &py))
            continue;
        if (px < bx.x0 || px > bx.x1 || py < bx.y0 || py > bx.y1)
            continue;
        m->cell_index[kept] = m->cell_index[c];
        m->cell_x[kept] = px;
        m->cell_y[kept] = py;
        kept++;
    }
    m->n_cells = kept;
    if (kept < 2)
        return err_fail (err, err_len,
                         "%s: the grid does not cover the area (%u grid points near it)", where,
                         kept);
    return 0;
}

/* Builds the cell map from message h's grid. where names the message. */
static int s_gmap_build (gmap_t *m, codes_handle *h, const area_t *area, const char *where, char *err,
                       size_t err_len)
{
    memset (m, 0, sizeof *m);
    size_t np = 0;
    if (codes_get_size (h, "values", &np) != 0 || np == 0)
        return err_fail (err, err_len, "%s: message has no values", where);
    m->n_points = np;
    s_get_str (h, "md5GridSection", m->md5, sizeof m->md5);

    /* The area's bounding box widened by two cells, and its lon/lat extent. */
    box_t bx = s_area_box (area, 2.0 * s_spacing_guess (h)), ll;
    crs_t *x = crs_open (4326, area->srid, err, err_len);
    if (!x)
        return -1;
    double *lat = NULL, *lon = NULL;
    int rc = -1;
    if (s_lonlat_extent (x, bx, &ll) != 0)
        err_set (err, err_len, "%s: the area's extent cannot be converted to lon/lat (EPSG:%d)",
                 where, (int) area->srid);
    else if (s_gmap_candidates (m, h, ll, &lat, &lon, where, err, err_len) == 0
             && s_gmap_project (m, x, lat, lon, bx, where, err, err_len) == 0
             && s_gmap_spacing (m, h, (bx.x0 + bx.x1) / 2, (bx.y0 + bx.y1) / 2, where, err,
                                err_len) == 0
             && s_gmap_weights (m, area, where, err, err_len) == 0)
        rc = 0;
    free (lat);
    free (lon);
    crs_close (&x);
    if (rc != 0)
        s_gmap_free (m);
    return rc;
}

/* The values of the map's cells in message h, NAN where the message has a
 * missing value (bitmap). */
static int s_gmap_read (const gmap_t *m, codes_handle *h, double *out, const char *where, char *err,
                      size_t err_len)
{
    int rc = codes_get_double_elements (h, "values", m->cell_index, (long) m->n_cells, out);
    if (rc != 0) {
        err_set (err, err_len, "%s: cannot decode values: %s", where, codes_get_error_message (rc));
        return -1;
    }
    if (s_get_long (h, "bitmapPresent", 0)) {
        double miss = 9999;
        codes_get_double (h, "missingValue", &miss);
        for (uint32_t c = 0; c < m->n_cells; c++)
            if (out[c] == miss)
                out[c] = NAN;
    }
    return 0;
}

/* Patch values from cell values (NAN cells left out of the weights). */
static int s_gmap_apply (const gmap_t *m, const double *cellv, float *out, uint32_t hour, char *err,
                       size_t err_len)
{
    for (uint32_t p = 0; p < m->n_patches; p++) {
        double s = 0, w = 0;
        for (uint32_t j = m->p_off[p]; j < m->p_off[p + 1]; j++) {
            double v = cellv[m->p_cell[j]];
            if (isnan (v))
                continue;
            s += m->p_w[j] * v;
            w += m->p_w[j];
        }
        if (!(w > 0)) {
            err_set (err, err_len, "hour %u: every grid cell of patch %u is missing", hour, p);
            return -1;
        }
        out[p] = (float) (s / w);
    }
    return 0;
}

/* "3, 5-7, 9" for the hours whose flag is 0 (at most a few runs). */
static void s_missing_hours (const unsigned char *have, uint32_t n, char *buf, size_t len)
{
    size_t used = 0;
    int runs = 0;
    buf[0] = '\0';
    for (uint32_t h = 0; h < n; h++) {
        if (have[h])
            continue;
        uint32_t e = h;
        while (e + 1 < n && !have[e + 1])
            e++;
        if (runs == 8) {
            snprintf (buf + used, len - used, ", ...");
            return;
        }
        int w = e > h ? snprintf (buf + used, len - used, "%s%u-%u", runs ? ", " : "", h, e)
                      : snprintf (buf + used, len - used, "%s%u", runs ? ", " : "", h);
        if (w < 0 || (size_t) w >= len - used)
            return;
        used += (size_t) w;
        runs++;
        h = e;
    }
}

/* One weather_grib_files call: its arguments, the cell map of the first
 * usable message, and per role (U or the field, V) the cell values of every
 * hour and the file each hour came from. */
typedef struct {
    const char *const *paths;
    size_t n;
    weather_field_t field;
    const char *short_name, *label;
    const area_t *area;
    int64_t start;
    uint32_t n_hours;
    int n_roles;
    gmap_t map;
    bool have_map;
    double *cells[2];   /* per role: n_hours * n_cells */
    int32_t *src[2];    /* per role and hour: file index, -1 none */
    int found_any[3];   /* first file holding each role, -1 none */
    char *err;
    size_t err_len;
} grib_read_t;

static void s_grib_read_free (grib_read_t *g)
{
    for (int r = 0; r < 2; r++) {
        free (g->cells[r]);
        free (g->src[r]);
    }
    s_gmap_free (&g->map);
}

/* The cell map from the first message inside the window, or the check
 * that a later one shares its grid. */
static int s_grib_grid (grib_read_t *g, codes_handle *h, const char *where)
{
    if (!g->have_map) {
        if (s_gmap_build (&g->map, h, g->area, where, g->err, g->err_len) != 0)
            return -1;
        g->have_map = true;
        for (int r = 0; r < g->n_roles; r++) {
            g->cells[r] = malloc ((size_t) g->n_hours * g->map.n_cells * sizeof *g->cells[r]);
            if (!g->cells[r])
                return err_fail (g->err, g->err_len, "out of memory");
        }
        return 0;
    }
    char md5[64];
    s_get_str (h, "md5GridSection", md5, sizeof md5);
    size_t np = 0;
    codes_get_size (h, "values", &np);
    if (strcmp (md5, g->map.md5) != 0 || np != g->map.n_points)
        return err_fail (g->err, g->err_len, "%s: its grid differs from the first message's",
                         where);
    return 0;
}

/* Message h (number msgno of file fi): when it is part of the field and
 * valid at an hour of the window, its cell values for that hour. *roles
 * collects the roles the file's messages play. 0 / -1. */
static int s_grib_message (grib_read_t *g, codes_handle *h, size_t fi, unsigned msgno,
                           int *roles)
{
    char where[1200];
    snprintf (where, sizeof where, "%s: message %u", g->paths[fi], msgno);
    int role = s_msg_role (h, g->field, g->short_name);
    if (role == ROLE_NONE)
        return 0;
    *roles |= role;
    if (g->found_any[role] < 0)
        g->found_any[role] = (int) fi;
    int64_t t;
    if (s_msg_valid_time (h, &t) != 0)
        return err_fail (g->err, g->err_len, "%s: no valid time (validityDate/validityTime)",
                         where);
    int64_t off = t - g->start;
    if (off < 0 || off % 3600 != 0 || off / 3600 >= (int64_t) g->n_hours)
        return 0;
    uint32_t hour = (uint32_t) (off / 3600);
    if (s_grib_grid (g, h, where) != 0)
        return -1;
    int r = role == ROLE_V ? 1 : 0;
    if (g->src[r][hour] >= 0) {
        char ts[32];
        utc_format (t, UTC_ISO_MINUTES, ts, sizeof ts);
        return err_fail (g->err, g->err_len,
                         "%s: a second %s message for hour %u (%s); the first is in %s", where,
                         role == ROLE_V ? "V" : g->label, hour, ts, g->paths[g->src[r][hour]]);
    }
    if (s_gmap_read (&g->map, h, g->cells[r] + (size_t) hour * g->map.n_cells, where, g->err,
                     g->err_len) != 0)
        return -1;
    g->src[r][hour] = (int32_t) fi;
    return 0;
}

/* Every message of file fi. 0 / -1. */
static int s_grib_file (grib_read_t *g, size_t fi)
{
    const char *path = g->paths[fi];
    FILE *f = file_open (path, g->err, g->err_len);
    if (!f)
        return -1;
    int roles = 0, rc = 0;
    unsigned msgno = 0;
    for (;;) {
        int ecode = 0;
        codes_handle *h = codes_handle_new_from_file (NULL, f, PRODUCT_GRIB, &ecode);
        if (!h && ecode == 0)
            break;
        msgno++;
        if (!h) {
            rc = err_fail (g->err, g->err_len, "%s: message %u is truncated or unreadable (%s)",
                           path, msgno, codes_get_error_message (ecode));
            break;
        }
        rc = s_grib_message (g, h, fi, msgno, &roles);
        codes_handle_delete (h);
        if (rc != 0)
            break;
    }
    fclose (f);
    if (rc != 0)
        return -1;
    if (msgno == 0)
        return err_fail (g->err, g->err_len, "%s: no GRIB message in the file", path);
    if (!roles)
        return err_fail (g->err, g->err_len, "%s: no %s message in the file", path, g->label);
    return 0;
}

/* After the last file: both components of WIND10 were seen, and every
 * hour of the window has its message(s). 0 / -1. */
static int s_grib_complete (grib_read_t *g)
{
    const int *found = g->found_any;
    if (g->field == WEATHER_WIND10 && (found[ROLE_MAIN] < 0 || found[ROLE_V] < 0)) {
        bool no_v = found[ROLE_V] < 0;
        return err_fail (g->err, g->err_len,
                         "%s: no %s message in %s (WIND10 needs both 10u and 10v)",
                         g->paths[no_v ? found[ROLE_MAIN] : found[ROLE_V]], no_v ? "10v" : "10u",
                         g->n == 1 ? "the file" : "any of the files");
    }
    unsigned char *have = malloc (g->n_hours);
    if (!have)
        return err_fail (g->err, g->err_len, "out of memory");
    for (int r = 0; r < g->n_roles; r++) {
        bool missing = false;
        for (uint32_t k = 0; k < g->n_hours; k++) {
            have[k] = g->src[r][k] >= 0;
            missing |= !have[k];
        }
        if (missing) {
            char list[256], ts[32];
            s_missing_hours (have, g->n_hours, list, sizeof list);
            utc_format (g->start, UTC_ISO_MINUTES, ts, sizeof ts);
            err_set (g->err, g->err_len,
                     "no %s data for hour(s) %s of the %u-hour window from %s in %s%s",
                     g->field == WEATHER_WIND10 ? (r ? "10v" : "10u") : g->label, list,
                     g->n_hours, ts, g->paths[0], g->n > 1 ? " and the other files" : "");
            free (have);
            return -1;
        }
    }
    free (have);
    return 0;
}

/* The patch values of every hour into out (allocated here), for WIND10
 * from the speed per cell. 0 / -1. */
static int s_grib_patches (grib_read_t *g, event_t *out)
{
    const gmap_t *map = &g->map;
    if (event_alloc (out, g->n_hours, g->area->n_patches, 0) != 0)
        return err_fail (g->err, g->err_len, "out of memory");
    out->start_unix = g->start;
    double *speed = NULL;
    if (g->field == WEATHER_WIND10 && !(speed = malloc (map->n_cells * sizeof *speed)))
        return err_fail (g->err, g->err_len, "out of memory");
    int rc = 0;
    for (uint32_t k = 0; k < g->n_hours && rc == 0; k++) {
        const double *cv = g->cells[0] + (size_t) k * map->n_cells;
        if (speed) {
            const double *vv = g->cells[1] + (size_t) k * map->n_cells;
            for (uint32_t c = 0; c < map->n_cells; c++)
                speed[c] = hypot (cv[c], vv[c]);
            cv = speed;
        }
        rc = s_gmap_apply (map, cv, out->gust + (size_t) k * g->area->n_patches, k, g->err,
                           g->err_len);
    }
    free (speed);
    return rc;
}

int weather_grib_files (const char *const *paths, size_t n, weather_field_t field,
                        const char *short_name, const area_t *area, int64_t start_unix,
                        uint32_t n_hours, event_t *out, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    if (field == WEATHER_NAMED && (!short_name || !*short_name))
        return err_fail (err, err_len, "weather: a named field needs a shortName");
    if (field != WEATHER_GUST && field != WEATHER_WIND10 && field != WEATHER_NAMED)
        return err_fail (err, err_len, "weather: unknown field %d", (int) field);
    if (!area || area->n_patches == 0 || n_hours == 0 || n == 0 || !paths)
        return err_fail (err, err_len,
                         "weather: need at least one file, one hour and an area with patches");
    grib_read_t g = {.paths = paths, .n = n, .field = field, .short_name = short_name,
                     .label = s_field_label (field, short_name), .area = area,
                     .start = start_unix, .n_hours = n_hours,
                     .n_roles = field == WEATHER_WIND10 ? 2 : 1, .found_any = {-1, -1, -1},
                     .err = err, .err_len = err_len};
    int rc = 0;
    for (int r = 0; r < g.n_roles && rc == 0; r++) {
        g.src[r] = malloc (n_hours * sizeof *g.src[r]);
        if (!g.src[r])
            rc = err_fail (err, err_len, "out of memory");
        else
            for (uint32_t k = 0; k < n_hours; k++)
                g.src[r][k] = -1;
    }
    for (size_t fi = 0; fi < n && rc == 0; fi++)
        rc = s_grib_file (&g, fi);
    if (rc == 0)
        rc = s_grib_complete (&g);
    if (rc == 0)
        rc = s_grib_patches (&g, out);
    s_grib_read_free (&g);
    if (rc != 0) {
        event_free (out);
        memset (out, 0, sizeof *out);
    }
    return rc;
}

/* ---- nearest grid point ----------------------------------------------- */

static int s_nearest_in (codes_handle *h, double lat, double lon, double *value, double *glat,
                       double *glon, int *index, const char *where, char *err, size_t err_len)
{
    int ecode = 0;
    codes_nearest *nr = codes_grib_nearest_new (h, &ecode);
    if (!nr) {
        err_set (err, err_len, "%s: no nearest-point search on this grid: %s", where,
                 codes_get_error_message (ecode));
        return -1;
    }
    double olat[4], olon[4], ov[4], od[4];
    int oi[4];
    size_t len = 4;
    ecode = codes_grib_nearest_find (nr, h, lat, lon, 0, olat, olon, ov, od, oi, &len);
    codes_grib_nearest_delete (nr);
    if (ecode != 0 || len == 0) {
        err_set (err, err_len, "%s: no grid point near %.6f, %.6f: %s", where, lat, lon,
                 codes_get_error_message (ecode));
        return -1;
    }
    size_t best = 0;
    for (size_t i = 1; i < len; i++)
        if (od[i] < od[best])
            best = i;
    if (s_get_long (h, "bitmapPresent", 0)) {
        double miss = 9999;
        codes_get_double (h, "missingValue", &miss);
        if (ov[best] == miss) {
            err_set (err, err_len, "%s: the grid point nearest %.6f, %.6f has a missing value",
                     where, lat, lon);
            return -1;
        }
    }
    *value = ov[best];
    *glat = olat[best];
    *glon = olon[best];
    *index = oi[best];
    return 0;
}

int weather_value_nearest (const char *grib_path, weather_field_t field, const char *short_name,
                           double lat, double lon, double *value, double *grid_lat,
                           double *grid_lon, char *err, size_t err_len)
{
    if (field == WEATHER_NAMED && (!short_name || !*short_name)) {
        err_set (err, err_len, "weather: a named field needs a shortName");
        return -1;
    }
    FILE *f = file_open (grib_path, err, err_len);
    if (!f)
        return -1;
    codes_handle *hu = NULL, *hv = NULL, *h = NULL;
    int rc = -1;
    unsigned msgno = 0;
    /* Pass 0 finds the first message of the field (U for WIND10); for
     * WIND10 pass 1 reads the file again for the V of the same valid time,
     * which may come before or after it. */
    int64_t t_u = 0;
    for (int pass = 0; pass < (field == WEATHER_WIND10 ? 2 : 1); pass++) {
        if (pass == 1) {
            if (!hu)
                break;
            rewind (f);
        }
        msgno = 0;
        for (;;) {
            int ecode = 0;
            h = codes_handle_new_from_file (NULL, f, PRODUCT_GRIB, &ecode);
            if (!h && ecode == 0)
                break;
            msgno++;
            if (!h) {
                err_set (err, err_len, "%s: message %u is truncated or unreadable (%s)", grib_path,
                         msgno, codes_get_error_message (ecode));
                goto done;
            }
            int role = s_msg_role (h, field, short_name);
            int64_t t = 0;
            if (pass == 0 && role == ROLE_MAIN) {
                hu = h;
                h = NULL;
                if (s_msg_valid_time (hu, &t_u) != 0)
                    t_u = INT64_MIN;
                break;
            }
            if (pass == 1 && role == ROLE_V && s_msg_valid_time (h, &t) == 0 && t == t_u) {
                hv = h;
                h = NULL;
                break;
            }
            codes_handle_delete (h);
            h = NULL;
        }
    }
    if (msgno == 0) {
        err_set (err, err_len, "%s: no GRIB message in the file", grib_path);
        goto done;
    }
    if (!hu || (field == WEATHER_WIND10 && !hv)) {
        err_set (err, err_len, "%s: no %s message in the file", grib_path,
                 field == WEATHER_WIND10 ? (hu ? "10v (at the valid time of the first 10u)" : "10u")
                                         : s_field_label (field, short_name));
        goto done;
    }
    char where[1100];
    snprintf (where, sizeof where, "%s", grib_path);
    double v, glat, glon;
    int idx;
    if (s_nearest_in (hu, lat, lon, &v, &glat, &glon, &idx, where, err, err_len) != 0)
        goto done;
    if (hv) {
        char m1[64], m2[64];
        s_get_str (hu, "md5GridSection", m1, sizeof m1);
        s_get_str (hv, "md5GridSection", m2, sizeof m2);
        double vv;
        if (strcmp (m1, m2) != 0) {
            err_set (err, err_len, "%s: 10u and 10v are on different grids", grib_path);
            goto done;
        }
        if (codes_get_double_element (hv, "values", idx, &vv) != 0) {
            err_set (err, err_len, "%s: cannot decode 10v", grib_path);
            goto done;
        }
        v = hypot (v, vv);
    }
    *value = v;
    if (grid_lat)
        *grid_lat = glat;
    if (grid_lon)
        *grid_lon = glon;
    rc = 0;
done:
    if (h)
        codes_handle_delete (h);
    if (hu)
        codes_handle_delete (hu);
    if (hv)
        codes_handle_delete (hv);
    fclose (f);
    return rc;
}

/* ---- CSV -------------------------------------------------------------- */

static char *s_trim (char *s)
{
    while (isspace ((unsigned char) *s))
        s++;
    char *e = s + strlen (s);
    while (e > s && isspace ((unsigned char) e[-1]))
        *--e = '\0';
    return s;
}

static bool s_parse_uint (const char *s, unsigned long *v)
{
    if (!isdigit ((unsigned char) *s))
        return false;
    char *end;
    errno = 0;
    *v = strtoul (s, &end, 10);
    return errno == 0 && *end == '\0';
}

/* One weather_csv call: the window, the rows seen so far (line_of, 0 for a
 * (hour, patch) not seen yet) and the event being filled. */
typedef struct {
    const char *path;
    const area_t *area;
    int64_t start;
    uint32_t n_hours;
    uint32_t *line_of;
    event_t *out;
    char *err;
    size_t err_len;
} csv_read_t;

/* Splits s in place at commas into at most 4 trimmed fields. Returns the
 * count (4 meaning "more than 3"). */
static int s_csv_fields (char *s, char **fld)
{
    int nf = 0;
    for (char *p = s; nf < 4;) {
        fld[nf++] = p;
        char *c = strchr (p, ',');
        if (!c)
            break;
        *c = '\0';
        p = c + 1;
    }
    for (int i = 0; i < nf && i < 3; i++)
        fld[i] = s_trim (fld[i]);
    return nf;
}

/* The hour of the window a row's hour field names: an index, or a UTC time
 * on a whole hour (utc.h). 1 for a time outside the window (the row is
 * skipped), 0, or -1 with the message. */
static int s_csv_hour (const csv_read_t *r, const char *text, uint32_t line,
                       unsigned long *hour)
{
    if (s_parse_uint (text, hour)) {
        if (*hour >= r->n_hours)
            return err_fail (r->err, r->err_len, "%s:%u: hour %lu is outside the %u-hour window",
                             r->path, line, *hour, r->n_hours);
        return 0;
    }
    int64_t t;
    if (utc_parse (text, 0, &t) != 0)
        return err_fail (r->err, r->err_len,
                         "%s:%u: hour '%s' is neither an hour index nor a UTC timestamp "
                         "YYYY-MM-DDTHH:MM[:SS][Z]", r->path, line, text);
    int64_t off = t - r->start;
    if (off % 3600 != 0)
        return err_fail (r->err, r->err_len,
                         "%s:%u: timestamp %s is not on a whole hour of the window", r->path,
                         line, text);
    if (off < 0 || off / 3600 >= (int64_t) r->n_hours)
        return 1;
    *hour = (unsigned long) (off / 3600);
    return 0;
}

/* One data row patch,hour,gust into the event. 0 / -1. */
static int s_csv_row (csv_read_t *r, char **fld, uint32_t line)
{
    const area_t *area = r->area;
    unsigned long patch, hour;
    if (!s_parse_uint (fld[0], &patch))
        return err_fail (r->err, r->err_len, "%s:%u: patch '%s' is not a patch index", r->path,
                         line, fld[0]);
    if (patch >= area->n_patches)
        return err_fail (r->err, r->err_len, "%s:%u: unknown patch %lu (the area has %u patches)",
                         r->path, line, patch, area->n_patches);
    int rc = s_csv_hour (r, fld[1], line, &hour);
    if (rc != 0)
        return rc < 0 ? -1 : 0;
    char *end;
    errno = 0;
    double g = strtod (fld[2], &end);
    if (!*fld[2] || *end != '\0' || errno == ERANGE || !isfinite (g) || g < 0)
        return err_fail (r->err, r->err_len, "%s:%u: gust '%s' is not a finite number >= 0 (m/s)",
                         r->path, line, fld[2]);
    size_t k = (size_t) hour * area->n_patches + patch;
    if (r->line_of[k])
        return err_fail (r->err, r->err_len,
                         "%s:%u: duplicate row for patch %lu hour %lu (first at line %u)",
                         r->path, line, patch, hour, r->line_of[k]);
    r->line_of[k] = line;
    r->out->gust[k] = (float) g;
    return 0;
}

/* Every line of the file's text buf (len bytes, split in place): the
 * header, then the rows. 0 / -1. */
static int s_csv_lines (csv_read_t *r, char *buf, size_t len)
{
    uint32_t line = 0;
    bool header = false;
    int rc = 0;
    for (char *p = buf, *end = buf + len; rc == 0 && p < end;) {
        char *nl = memchr (p, '\n', (size_t) (end - p));
        if (nl)
            *nl = '\0';
        char *s = s_trim (p);
        p = nl ? nl + 1 : end;
        line++;
        if (!*s)
            continue;
        char *fld[4] = {NULL};
        int nf = s_csv_fields (s, fld);
        if (nf != 3)
            rc = err_fail (r->err, r->err_len, "%s:%u: expected 3 fields (patch,hour,gust), got %s",
                           r->path, line, nf > 3 ? "more" : nf == 2 ? "2" : "1");
        else if (header)
            rc = s_csv_row (r, fld, line);
        else if (strcasecmp (fld[0], "patch") != 0 || strcasecmp (fld[1], "hour") != 0
                 || strcasecmp (fld[2], "gust") != 0)
            rc = err_fail (r->err, r->err_len, "%s:%u: the header must be patch,hour,gust",
                           r->path, line);
        else
            header = true;
    }
    if (rc != 0)
        return -1;
    if (!header)
        return err_fail (r->err, r->err_len,
                         "%s:%u: empty file, expected the header patch,hour,gust", r->path, line);
    size_t cells = (size_t) r->n_hours * r->area->n_patches, n_missing = 0, first = 0;
    for (size_t k = 0; k < cells; k++)
        if (!r->line_of[k] && n_missing++ == 0)
            first = k;
    if (n_missing)
        return err_fail (r->err, r->err_len,
                         "%s:%u: end of file: no row for patch %zu hour %zu (%zu rows missing)",
                         r->path, line, first % r->area->n_patches, first / r->area->n_patches,
                         n_missing);
    return 0;
}

int weather_csv (const char *path, const area_t *area, int64_t start_unix, uint32_t n_hours,
                 event_t *out, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    if (!area || area->n_patches == 0 || n_hours == 0)
        return err_fail (err, err_len, "%s: need at least one hour and an area with patches",
                         path);
    size_t len = 0;
    char *buf = file_read (path, &len, err, err_len);
    if (!buf)
        return -1;
    csv_read_t r = {.path = path, .area = area, .start = start_unix, .n_hours = n_hours,
                    .out = out, .err = err, .err_len = err_len};
    r.line_of = calloc ((size_t) n_hours * area->n_patches, sizeof *r.line_of);
    int rc;
    if (!r.line_of || event_alloc (out, n_hours, area->n_patches, 0) != 0)
        rc = err_fail (err, err_len, "out of memory");
    else {
        out->start_unix = start_unix;
        rc = s_csv_lines (&r, buf, len);
    }
    free (r.line_of);
    free (buf);
    if (rc != 0) {
        event_free (out);
        memset (out, 0, sizeof *out);
    }
    return rc;
}
