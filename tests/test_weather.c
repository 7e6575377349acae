/*
 * test_weather.c - the weather importers (weather.h).
 *
 * On the real HRRR file (10 m U only, Lambert conformal 3 km): the value at
 * the grid point nearest Detroit locations equals what eccodes' own
 * `grib_ls -l LAT,LON` prints; asking GUST or WIND10 of it fails naming the
 * file and the missing field; patch values equal an independent computation
 * of the documented rule from `grib_get_data` output. On GRIB2 files the
 * test writes with eccodes: hour placement from reference time + step,
 * multi-message and one-file-per-hour inputs, missing and duplicate hours,
 * wind speed from U/V per grid point, a truncated file. CSV: a good file in
 * both hour forms and each error naming file:line.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "weather.h"

#include <eccodes.h>
#include <math.h>
#include <proj.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static char err[2048];
static char hrrr[1024];
static char tmpdir[128];

static int64_t utc (int y, int mo, int d, int h)
{
    struct tm tm = {0};
    tm.tm_year = y - 1900;
    tm.tm_mon = mo - 1;
    tm.tm_mday = d;
    tm.tm_hour = h;
    return (int64_t) timegm (&tm);
}

/* HRRR run 2023-07-22 06z, step 1 h: valid 07z. */
static int64_t hrrr_valid (void)
{
    return utc (2023, 7, 22, 7);
}

/* Lon/lat -> UTM 17N (EPSG:32617) with PROJ, for building test areas. */
static void to_utm (double lat, double lon, double *x, double *y)
{
    PJ_CONTEXT *ctx = proj_context_create ();
    PJ *raw = proj_create_crs_to_crs (ctx, "EPSG:4326", "EPSG:32617", NULL);
    PJ *pj = proj_normalize_for_visualization (ctx, raw);
    PJ_COORD c = proj_trans (pj, PJ_FWD, proj_coord (lon, lat, 0, 0));
    *x = c.xy.x;
    *y = c.xy.y;
    proj_destroy (pj);
    proj_destroy (raw);
    proj_context_destroy (ctx);
}

/* An area holding only patches (boxes x0, y0, x1, y1), in EPSG:32617. */
static area_t *patch_area (const double *boxes, uint32_t n)
{
    area_t *a = area_new (0, 0, 0, 0, n, 0);
    assert_non_null (a);
    a->srid = 32617;
    memcpy (a->patch_box, boxes, (size_t) n * 4 * sizeof *boxes);
    return a;
}

static int setup (void **state)
{
    (void) state;
    const char *data = getenv ("RESIL_DATA_DIR");
    if (!data || !*data) {
        fprintf (stderr, "RESIL_DATA_DIR is not set: run the test through ctest\n");
        return -1;
    }
    snprintf (hrrr, sizeof hrrr, "%s/grib2/hrrr-10u/hrrr.t06z.wrfsfcf01-UGRD.grib2", data);
    snprintf (tmpdir, sizeof tmpdir, "/tmp/test_weather_%d", (int) getpid ());
    char cmd[512];
    snprintf (cmd, sizeof cmd, "rm -rf %s && mkdir -p %s", tmpdir, tmpdir);
    return system (cmd) == 0 ? 0 : -1;
}

static int teardown (void **state)
{
    (void) state;
    char cmd[512];
    snprintf (cmd, sizeof cmd, "rm -rf %s", tmpdir);
    return system (cmd) == 0 ? 0 : -1;
}

/* ---- the real HRRR file ------------------------------------------------ */

/* Runs grib_ls -l and returns the value at the chosen point and its
 * printed lat/lon, with the number of significant digits of the value. */
static void grib_ls_nearest (double lat, double lon, char *value_txt, size_t vlen,
                             double *glat, double *glon)
{
    char cmd[2048], line[1024];
    snprintf (cmd, sizeof cmd, "grib_ls -l %.6f,%.6f -p shortName '%s'", lat, lon, hrrr);
    FILE *p = popen (cmd, "r");
    assert_non_null (p);
    char vals[4][64] = {{0}};
    int chosen = 0, have_vals = 0;
    while (fgets (line, sizeof line, p)) {
        char sn[32], v[4][64];
        if (sscanf (line, "%31s %63s %63s %63s %63s", sn, v[0], v[1], v[2], v[3]) == 5 &&
            strcmp (sn, "10u") == 0) {
            memcpy (vals, v, sizeof vals);
            have_vals = 1;
        }
        const char *g = strstr (line, "Grid Point chosen #");
        if (g) {
            int idx;
            assert_int_equal (sscanf (g, "Grid Point chosen #%d index=%d latitude=%lf longitude=%lf",
                                      &chosen, &idx, glat, glon), 4);
        }
    }
    assert_int_equal (pclose (p), 0);
    assert_true (have_vals);
    assert_true (chosen >= 1 && chosen <= 4);
    snprintf (value_txt, vlen, "%s", vals[chosen - 1]);
}

static void test_hrrr_nearest_equals_grib_ls (void **state)
{
    (void) state;
    const double pts[][2] = {{42.33, -83.05}, {42.40, -83.20}, {42.25, -82.95}, {42.5101, -83.3499}};
    for (size_t i = 0; i < sizeof pts / sizeof pts[0]; i++) {
        double v, glat, glon, ref_lat, ref_lon;
        char txt[64];
        assert_int_equal (weather_value_nearest (hrrr, WEATHER_NAMED, "10u", pts[i][0], pts[i][1], &v,
                                                 &glat, &glon, err, sizeof err), 0);
        grib_ls_nearest (pts[i][0], pts[i][1], txt, sizeof txt, &ref_lat, &ref_lon);
        /* grib_ls prints 6 significant digits: agree to half a unit of the
         * last one, and on the grid point to its printed 2 decimals. */
        double ref = strtod (txt, NULL);
        double ulp = ref != 0 ? pow (10, floor (log10 (fabs (ref))) - 5) : 1e-6;
        if (fabs (v - ref) > 0.5 * ulp * 1.0001)
            fail_msg ("point %zu: weather %.9g, grib_ls %s", i, v, txt);
        assert_true (fabs (glat - ref_lat) <= 0.005 + 1e-9);
        assert_true (fabs (glon - ref_lon) <= 0.005 + 1e-9);
    }
    /* The documented point: 10u = 1.35 m/s about 1.46 km from 42.33 N 83.05 W. */
    double v;
    assert_int_equal (weather_value_nearest (hrrr, WEATHER_NAMED, "10u", 42.33, -83.05, &v, NULL,
                                             NULL, err, sizeof err), 0);
    assert_true (fabs (v - 1.35) < 0.005);
}

static void test_hrrr_missing_fields (void **state)
{
    (void) state;
    double v;
    assert_int_equal (weather_value_nearest (hrrr, WEATHER_GUST, NULL, 42.33, -83.05, &v, NULL, NULL,
                                             err, sizeof err), -1);
    assert_non_null (strstr (err, hrrr));
    assert_non_null (strstr (err, "GUST"));
    assert_int_equal (weather_value_nearest (hrrr, WEATHER_WIND10, NULL, 42.33, -83.05, &v, NULL,
                                             NULL, err, sizeof err), -1);
    assert_non_null (strstr (err, "10v"));

    double x, y;
    to_utm (42.33, -83.05, &x, &y);
    double box[4] = {x - 1500, y - 1500, x + 1500, y + 1500};
    area_t *a = patch_area (box, 1);
    const char *paths[1] = {hrrr};
    event_t ev;
    assert_int_equal (weather_grib_files (paths, 1, WEATHER_GUST, NULL, a, hrrr_valid (), 1, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, hrrr));
    assert_non_null (strstr (err, "GUST"));
    assert_null (ev.gust);
    assert_int_equal (weather_grib_files (paths, 1, WEATHER_WIND10, NULL, a, hrrr_valid (), 1, &ev,
                                          err, sizeof err), -1);
    assert_non_null (strstr (err, "10v"));
    assert_non_null (strstr (err, hrrr));
    /* The right field but a window without its valid time: hour 0 missing. */
    assert_int_equal (weather_grib_files (paths, 1, WEATHER_NAMED, "10u", a, hrrr_valid () + 3600, 2,
                                          &ev, err, sizeof err), -1);
    assert_non_null (strstr (err, "hour(s) 0-1"));
    /* A device is no GRIB file: refused before eccodes reads from it
     * (/dev/zero would never end). */
    const char *dev[1] = {"/dev/zero"};
    assert_int_equal (weather_grib_files (dev, 1, WEATHER_GUST, NULL, a, hrrr_valid (), 1, &ev, err,
                                          sizeof err), -1);
    assert_string_equal (err, "cannot read /dev/zero: not a regular file");
    assert_int_equal (weather_value_nearest ("/dev/zero", WEATHER_GUST, NULL, 42.33, -83.05, &v,
                                             NULL, NULL, err, sizeof err), -1);
    assert_string_equal (err, "cannot read /dev/zero: not a regular file");
    area_destroy (&a);
}

typedef struct {
    long index;
    double x, y, v;
} gpt_t;

/* The grid points of the HRRR file within a lat/lon box, from grib_get_data
 * (its output order is the values order), projected to UTM 17N. */
static gpt_t *hrrr_points (double la0, double la1, double lo0, double lo1, size_t *n)
{
    char cmd[2048], line[256];
    snprintf (cmd, sizeof cmd, "grib_get_data -L '%%.8f %%.8f' -F '%%.10e' '%s'", hrrr);
    FILE *p = popen (cmd, "r");
    assert_non_null (p);
    size_t cap = 1024, len = 0;
    gpt_t *pts = malloc (cap * sizeof *pts);
    long idx = -1;
    PJ_CONTEXT *ctx = proj_context_create ();
    PJ *raw = proj_create_crs_to_crs (ctx, "EPSG:4326", "EPSG:32617", NULL);
    PJ *pj = proj_normalize_for_visualization (ctx, raw);
    while (fgets (line, sizeof line, p)) {
        double la, lo, v;
        if (sscanf (line, "%lf %lf %lf", &la, &lo, &v) != 3)
            continue; /* the header */
        idx++;
        if (lo > 180)
            lo -= 360;
        if (la < la0 || la > la1 || lo < lo0 || lo > lo1)
            continue;
        if (len == cap)
            pts = realloc (pts, (cap *= 2) * sizeof *pts);
        PJ_COORD c = proj_trans (pj, PJ_FWD, proj_coord (lo, la, 0, 0));
        pts[len++] = (gpt_t){idx, c.xy.x, c.xy.y, v};
    }
    assert_int_equal (pclose (p), 0);
    assert_int_equal (idx + 1, 1799 * 1059);
    proj_destroy (pj);
    proj_destroy (raw);
    proj_context_destroy (ctx);
    *n = len;
    return pts;
}

static const gpt_t *by_index (const gpt_t *pts, size_t n, long index)
{
    for (size_t i = 0; i < n; i++)
        if (pts[i].index == index)
            return &pts[i];
    return NULL;
}

/* The documented rule, computed here from grib_get_data: cell = square of
 * the spacing to the i and j neighbours of the point nearest the area's
 * centre; area-weighted mean of overlapping cells, or the nearest cell when
 * the patch is smaller than a cell or holds no cell centre. */
static double expected_patch (const gpt_t *pts, size_t n, const double *b, double w, double h,
                              int *n_used)
{
    double s = 0, ws = 0;
    int inside = 0, used = 0;
    if ((b[2] - b[0]) * (b[3] - b[1]) >= w * h) {
        for (size_t i = 0; i < n; i++) {
            double ox = fmin (b[2], pts[i].x + w / 2) - fmax (b[0], pts[i].x - w / 2);
            double oy = fmin (b[3], pts[i].y + h / 2) - fmax (b[1], pts[i].y - h / 2);
            if (ox > 0 && oy > 0) {
                s += ox * oy * pts[i].v;
                ws += ox * oy;
                used++;
                inside |= pts[i].x >= b[0] && pts[i].x < b[2] && pts[i].y >= b[1] && pts[i].y < b[3];
            }
        }
    }
    if (inside) {
        *n_used = used;
        return s / ws;
    }
    double cx = (b[0] + b[2]) / 2, cy = (b[1] + b[3]) / 2, best = INFINITY, v = NAN;
    for (size_t i = 0; i < n; i++) {
        double d = hypot (pts[i].x - cx, pts[i].y - cy);
        if (d < best) {
            best = d;
            v = pts[i].v;
        }
    }
    *n_used = 1;
    return v;
}

static void test_hrrr_patch_mapping (void **state)
{
    (void) state;
    double x0, y0;
    to_utm (42.33, -83.05, &x0, &y0);
    x0 = floor (x0 / 1000) * 1000;
    y0 = floor (y0 / 1000) * 1000;
    /* Six 3 km patches, a 5 km one, a 1 km one (smaller than a cell) and a
     * 9 km x 0.5 km strip (smaller than a cell in area). */
    double boxes[][4] = {
        {x0, y0, x0 + 3000, y0 + 3000},
        {x0 + 3000, y0, x0 + 6000, y0 + 3000},
        {x0 + 6000, y0, x0 + 9000, y0 + 3000},
        {x0, y0 + 3000, x0 + 3000, y0 + 6000},
        {x0 + 3000, y0 + 3000, x0 + 6000, y0 + 6000},
        {x0 + 6000, y0 + 3000, x0 + 9000, y0 + 6000},
        {x0 - 8000, y0 - 7000, x0 - 3000, y0 - 2000},
        {x0 + 1200, y0 + 7200, x0 + 2200, y0 + 8200},
        {x0 - 9000, y0 + 9000, x0, y0 + 9500},
    };
    uint32_t np = sizeof boxes / sizeof boxes[0];
    area_t *a = patch_area (&boxes[0][0], np);
    const char *paths[1] = {hrrr};
    event_t ev;
    if (weather_grib_files (paths, 1, WEATHER_NAMED, "10u", a, hrrr_valid (), 1, &ev, err,
                            sizeof err) != 0)
        fail_msg ("%s", err);
    assert_int_equal (ev.n_hours, 1);
    assert_int_equal (ev.n_patches, np);
    assert_int_equal (ev.start_unix, hrrr_valid ());

    size_t n;
    gpt_t *pts = hrrr_points (42.1, 42.6, -83.4, -82.7, &n);
    assert_true (n > 100);
    /* The point nearest the area's centre and its neighbours (Ni = 1799,
     * i consecutive). The area's bounding box centre, as documented. */
    double bx0 = INFINITY, by0 = INFINITY, bx1 = -INFINITY, by1 = -INFINITY;
    for (uint32_t p = 0; p < np; p++) {
        bx0 = fmin (bx0, boxes[p][0]);
        by0 = fmin (by0, boxes[p][1]);
        bx1 = fmax (bx1, boxes[p][2]);
        by1 = fmax (by1, boxes[p][3]);
    }
    double cx = (bx0 + bx1) / 2, cy = (by0 + by1) / 2, best = INFINITY;
    const gpt_t *c0 = NULL;
    for (size_t i = 0; i < n; i++) {
        double d = hypot (pts[i].x - cx, pts[i].y - cy);
        if (d < best) {
            best = d;
            c0 = &pts[i];
        }
    }
    const gpt_t *ci = by_index (pts, n, c0->index + 1), *cj = by_index (pts, n, c0->index + 1799);
    assert_non_null (ci);
    assert_non_null (cj);
    double w = hypot (ci->x - c0->x, ci->y - c0->y), h = hypot (cj->x - c0->x, cj->y - c0->y);
    /* HRRR's 3 km spacing seen in UTM: within 2 % of 3 km. */
    assert_true (fabs (w - 3000) < 60 && fabs (h - 3000) < 60);

    int multi = 0;
    for (uint32_t p = 0; p < np; p++) {
        int used;
        double want = expected_patch (pts, n, boxes[p], w, h, &used);
        if (fabs (ev.gust[p] - want) > 1e-6)
            fail_msg ("patch %u: weather %.9f, expected %.9f (%d cells)", p, ev.gust[p], want, used);
        if (p < 7 && used > 1)
            multi++;
        if (p >= 7)
            assert_int_equal (used, 1);
    }
    /* The weighting was exercised: 3 km and 5 km patches blend cells. */
    assert_true (multi >= 6);

    event_free (&ev);
    /* A patch far outside the HRRR domain is an error naming the file. */
    double far[4] = {x0, y0 - 4.0e6, x0 + 3000, y0 - 4.0e6 + 3000};
    area_t *b = patch_area (far, 1);
    assert_int_equal (weather_grib_files (paths, 1, WEATHER_NAMED, "10u", b, hrrr_valid (), 1, &ev,
                                          err, sizeof err), -1);
    assert_non_null (strstr (err, hrrr));
    area_destroy (&b);
    free (pts);
    area_destroy (&a);
}

static void copy_prefix (const char *from, const char *to, long nbytes)
{
    FILE *in = fopen (from, "rb"), *out = fopen (to, "wb");
    assert_non_null (in);
    assert_non_null (out);
    char buf[65536];
    long left = nbytes;
    while (left != 0) {
        size_t want = left < 0 || left > (long) sizeof buf ? sizeof buf : (size_t) left;
        size_t got = fread (buf, 1, want, in);
        if (got == 0)
            break;
        assert_int_equal (fwrite (buf, 1, got, out), got);
        if (left > 0)
            left -= (long) got;
    }
    fclose (in);
    fclose (out);
}

static void test_truncated_grib (void **state)
{
    (void) state;
    double x, y;
    to_utm (42.33, -83.05, &x, &y);
    double box[4] = {x - 1500, y - 1500, x + 1500, y + 1500};
    area_t *a = patch_area (box, 1);
    const long cuts[] = {100000, 2381615 - 10, 8};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        char path[512];
        snprintf (path, sizeof path, "%s/truncated-%zu.grib2", tmpdir, i);
        copy_prefix (hrrr, path, cuts[i]);
        const char *paths[1] = {path};
        event_t ev;
        assert_int_equal (weather_grib_files (paths, 1, WEATHER_NAMED, "10u", a, hrrr_valid (), 1,
                                              &ev, err, sizeof err), -1);
        assert_non_null (strstr (err, path));
        assert_null (ev.gust);
        double v;
        assert_int_equal (weather_value_nearest (path, WEATHER_NAMED, "10u", 42.33, -83.05, &v, NULL,
                                                 NULL, err, sizeof err), -1);
        assert_non_null (strstr (err, path));
    }
    area_destroy (&a);
}

/* ---- synthetic GRIB2 ------------------------------------------------- */

/* A regular 0.05 degree lat/lon grid over Detroit: 42.00-42.60 N,
 * 83.40-82.70 W, north to south (the sample's scanning). */
enum { SNI = 15, SNJ = 13 };

/* Writes (appends) one message: field shortName, reference time ref + step
 * hours, values f(i, j). */
static void write_msg (const char *path, const char *mode, const char *short_name, int64_t ref,
                       long step, double (*f) (int i, int j, double k), double k)
{
    codes_handle *h = codes_grib_handle_new_from_samples (NULL, "regular_ll_sfc_grib2");
    assert_non_null (h);
    assert_int_equal (codes_set_long (h, "Ni", SNI), 0);
    assert_int_equal (codes_set_long (h, "Nj", SNJ), 0);
    assert_int_equal (codes_set_double (h, "latitudeOfFirstGridPointInDegrees", 42.60), 0);
    assert_int_equal (codes_set_double (h, "longitudeOfFirstGridPointInDegrees", 276.60), 0);
    assert_int_equal (codes_set_double (h, "latitudeOfLastGridPointInDegrees", 42.00), 0);
    assert_int_equal (codes_set_double (h, "longitudeOfLastGridPointInDegrees", 277.30), 0);
    assert_int_equal (codes_set_double (h, "iDirectionIncrementInDegrees", 0.05), 0);
    assert_int_equal (codes_set_double (h, "jDirectionIncrementInDegrees", 0.05), 0);
    size_t len = strlen (short_name);
    assert_int_equal (codes_set_string (h, "shortName", short_name, &len), 0);
    time_t t = (time_t) ref;
    struct tm tm;
    gmtime_r (&t, &tm);
    assert_int_equal (codes_set_long (h, "dataDate", (tm.tm_year + 1900) * 10000L + (tm.tm_mon + 1) * 100L + tm.tm_mday), 0);
    assert_int_equal (codes_set_long (h, "dataTime", tm.tm_hour * 100L), 0);
    assert_int_equal (codes_set_long (h, "indicatorOfUnitOfTimeRange", 1), 0);
    assert_int_equal (codes_set_long (h, "forecastTime", step), 0);
    double vals[SNI * SNJ];
    for (int j = 0; j < SNJ; j++)
        for (int i = 0; i < SNI; i++)
            vals[j * SNI + i] = f (i, j, k);
    assert_int_equal (codes_set_double_array (h, "values", vals, SNI * SNJ), 0);
    assert_int_equal (codes_write_message (h, path, mode), 0);
    codes_handle_delete (h);
}

static double f_const (int i, int j, double k)
{
    (void) i;
    (void) j;
    return k;
}

/* U alternating +-3 by column, V = 4: speed 5 everywhere while the mean
 * vector over two columns has speed 4. */
static double f_u_alt (int i, int j, double k)
{
    (void) j;
    (void) k;
    return i % 2 ? 3.0 : -3.0;
}

/* Three 3 km patches and a 1 km one around Detroit's centre. */
static area_t *detroit_area (void)
{
    double x, y;
    to_utm (42.33, -83.05, &x, &y);
    double boxes[4][4] = {
        {x - 4500, y - 1500, x - 1500, y + 1500},
        {x - 1500, y - 1500, x + 1500, y + 1500},
        {x + 1500, y - 1500, x + 4500, y + 1500},
        {x - 500, y + 2000, x + 500, y + 3000},
    };
    return patch_area (&boxes[0][0], 4);
}

static void check_hours (const event_t *ev, const double *want)
{
    for (uint32_t h = 0; h < ev->n_hours; h++)
        for (uint32_t p = 0; p < ev->n_patches; p++)
            if (fabs (ev->gust[h * ev->n_patches + p] - want[h]) > 1e-5)
                fail_msg ("hour %u patch %u: %.6f, want %.6f", h, p, ev->gust[h * ev->n_patches + p],
                          want[h]);
}

static void test_synthetic_multi_message (void **state)
{
    (void) state;
    area_t *a = detroit_area ();
    int64_t ref = utc (2024, 10, 31, 0), start = utc (2024, 10, 31, 6);
    char path[512];
    snprintf (path, sizeof path, "%s/multi.grib2", tmpdir);
    /* Hours out of order, mixed reference times and steps; one message
     * before and one after the window, and another field, all ignored. */
    write_msg (path, "w", "gust", ref, 8, f_const, 12.0);                 /* 08z -> hour 2 */
    write_msg (path, "a", "2t", ref, 6, f_const, 290.0);                  /* other field */
    write_msg (path, "a", "gust", start, 0, f_const, 10.0);               /* 06z -> hour 0 */
    write_msg (path, "a", "gust", ref, 5, f_const, 99.0);                 /* 05z: before */
    write_msg (path, "a", "gust", utc (2024, 10, 31, 3), 4, f_const, 11.0); /* 07z -> hour 1 */
    write_msg (path, "a", "gust", ref, 9, f_const, 13.0);                 /* 09z -> hour 3 */
    write_msg (path, "a", "gust", ref, 10, f_const, 98.0);                /* 10z: after */
    const char *paths[1] = {path};
    event_t ev;
    if (weather_grib_files (paths, 1, WEATHER_GUST, NULL, a, start, 4, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const double want[4] = {10, 11, 12, 13};
    check_hours (&ev, want);
    event_free (&ev);

    /* The window one hour earlier: the 05z message becomes hour 0. */
    if (weather_grib_files (paths, 1, WEATHER_GUST, NULL, a, start - 3600, 4, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const double want2[4] = {99, 10, 11, 12};
    check_hours (&ev, want2);
    event_free (&ev);

    /* A window reaching past the data: hours 4 and 5 missing (10z exists). */
    assert_int_equal (weather_grib_files (paths, 1, WEATHER_GUST, NULL, a, start, 7, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, "hour(s) 5-6"));

    /* A second message for hour 2 is an error naming both files. */
    char dup[512];
    snprintf (dup, sizeof dup, "%s/dup.grib2", tmpdir);
    write_msg (dup, "w", "gust", start, 2, f_const, 12.5);
    const char *paths2[2] = {path, dup};
    assert_int_equal (weather_grib_files (paths2, 2, WEATHER_GUST, NULL, a, start, 4, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, dup));
    assert_non_null (strstr (err, path));
    assert_non_null (strstr (err, "hour 2"));
    area_destroy (&a);
}

static void test_synthetic_file_per_hour (void **state)
{
    (void) state;
    area_t *a = detroit_area ();
    int64_t start = utc (2023, 3, 3, 15);
    char paths_buf[6][512];
    const char *paths[6];
    for (int h = 0; h < 6; h++) {
        snprintf (paths_buf[h], sizeof paths_buf[h], "%s/hour-%d.grib2", tmpdir, h);
        /* Each file a 1 h forecast from the previous hour. */
        write_msg (paths_buf[h], "w", "gust", start + (h - 1) * 3600, 1, f_const, 20.0 + h);
        paths[h] = paths_buf[h];
    }
    /* Files given in any order. */
    const char *shuffled[6] = {paths[3], paths[0], paths[5], paths[1], paths[4], paths[2]};
    event_t ev;
    if (weather_grib_files (shuffled, 6, WEATHER_GUST, NULL, a, start, 6, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const double want[6] = {20, 21, 22, 23, 24, 25};
    check_hours (&ev, want);
    assert_string_equal (ev.name, "");
    assert_int_equal (ev.n_observed, 0);
    event_free (&ev);

    /* Hour 2's file left out: the error names hour 2. */
    const char *gap[5] = {paths[0], paths[1], paths[3], paths[4], paths[5]};
    assert_int_equal (weather_grib_files (gap, 5, WEATHER_GUST, NULL, a, start, 6, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, "hour(s) 2 "));
    assert_null (ev.gust);

    /* A file without the asked field names the file. */
    char other[512];
    snprintf (other, sizeof other, "%s/t2m.grib2", tmpdir);
    write_msg (other, "w", "2t", start, 0, f_const, 280.0);
    const char *withother[7] = {paths[0], paths[1], paths[2], other, paths[3], paths[4], paths[5]};
    assert_int_equal (weather_grib_files (withother, 7, WEATHER_GUST, NULL, a, start, 6, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, other));
    assert_non_null (strstr (err, "GUST"));

    /* A file that is not GRIB at all. */
    char junk[512];
    snprintf (junk, sizeof junk, "%s/junk.grib2", tmpdir);
    FILE *f = fopen (junk, "w");
    fputs ("patch,hour,gust\n0,0,1\n", f);
    fclose (f);
    const char *jp[1] = {junk};
    assert_int_equal (weather_grib_files (jp, 1, WEATHER_GUST, NULL, a, start, 1, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, junk));
    area_destroy (&a);
}

static void test_synthetic_wind10 (void **state)
{
    (void) state;
    area_t *a = detroit_area ();
    int64_t start = utc (2023, 8, 24, 18);
    char uv[512], u_only[512], v_only[512];
    snprintf (uv, sizeof uv, "%s/uv.grib2", tmpdir);
    snprintf (u_only, sizeof u_only, "%s/u.grib2", tmpdir);
    snprintf (v_only, sizeof v_only, "%s/v.grib2", tmpdir);
    for (int h = 0; h < 3; h++) {
        write_msg (uv, h ? "a" : "w", "10u", start, h, f_u_alt, 0);
        write_msg (uv, "a", "10v", start, h, f_const, 4.0);
        write_msg (u_only, h ? "a" : "w", "10u", start, h, f_u_alt, 0);
        write_msg (v_only, h ? "a" : "w", "10v", start, h, f_const, 4.0);
    }
    const char *p1[1] = {uv};
    event_t ev;
    if (weather_grib_files (p1, 1, WEATHER_WIND10, NULL, a, start, 3, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    /* Speed per grid point, then mean: exactly 5, not the mean vector's 4. */
    const double want[3] = {5, 5, 5};
    check_hours (&ev, want);
    event_free (&ev);
    /* U and V in separate files. */
    const char *p2[2] = {v_only, u_only};
    if (weather_grib_files (p2, 2, WEATHER_WIND10, NULL, a, start, 3, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    check_hours (&ev, want);
    event_free (&ev);
    /* U alone: the error names the missing 10v. */
    const char *p3[1] = {u_only};
    assert_int_equal (weather_grib_files (p3, 1, WEATHER_WIND10, NULL, a, start, 3, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, "10v"));
    /* The nearest-point speed. */
    double v;
    assert_int_equal (weather_value_nearest (uv, WEATHER_WIND10, NULL, 42.33, -83.05, &v, NULL, NULL,
                                             err, sizeof err), 0);
    assert_true (fabs (v - 5.0) < 1e-9);

    /* A multi-message file whose last message is cut short. */
    char cut[512];
    snprintf (cut, sizeof cut, "%s/uv-cut.grib2", tmpdir);
    FILE *f = fopen (uv, "rb");
    fseek (f, 0, SEEK_END);
    long size = ftell (f);
    fclose (f);
    copy_prefix (uv, cut, size - 20);
    const char *p4[1] = {cut};
    assert_int_equal (weather_grib_files (p4, 1, WEATHER_WIND10, NULL, a, start, 3, &ev, err,
                                          sizeof err), -1);
    assert_non_null (strstr (err, cut));
    area_destroy (&a);
}

/* ---- CSV ------------------------------------------------------------- */

static void write_text (const char *path, const char *text)
{
    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fputs (text, f);
    fclose (f);
}

static area_t *two_patches (void)
{
    double boxes[2][4] = {{0, 0, 3000, 3000}, {3000, 0, 6000, 3000}};
    return patch_area (&boxes[0][0], 2);
}

static void test_csv_good (void **state)
{
    (void) state;
    area_t *a = two_patches ();
    char path[512];
    snprintf (path, sizeof path, "%s/good.csv", tmpdir);
    write_text (path, "Patch, Hour, Gust\r\n"
                      "1,0,11.5\r\n"
                      "0,0,10\r\n"
                      "\r\n"
                      "0,1,20.25\r\n"
                      "1, 1 ,0\r\n"
                      "0,2,1e1\r\n"
                      "1,2,30\r\n");
    event_t ev;
    if (weather_csv (path, a, 1000 * 3600, 3, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const float want[6] = {10, 11.5f, 20.25f, 0, 10, 30};
    assert_int_equal (ev.n_hours, 3);
    assert_int_equal (ev.n_patches, 2);
    assert_int_equal (ev.start_unix, 1000 * 3600);
    for (int k = 0; k < 6; k++)
        assert_true (ev.gust[k] == want[k]);
    event_free (&ev);

    /* Timestamps: rows outside the window are ignored. */
    snprintf (path, sizeof path, "%s/stamps.csv", tmpdir);
    write_text (path, "patch,hour,gust\n"
                      "0,2024-10-31T05:00Z,99\n"
                      "0,2024-10-31T06:00:00Z,1\n"
                      "1,2024-10-31 06:00,2\n"
                      "0,2024-10-31T07:00,3\n"
                      "1,2024-10-31T07:00:00,4\n"
                      "1,2024-10-31T08:00Z,98\n");
    if (weather_csv (path, a, utc (2024, 10, 31, 6), 2, &ev, err, sizeof err) != 0)
        fail_msg ("%s", err);
    for (int k = 0; k < 4; k++)
        assert_true (ev.gust[k] == (float) (k + 1));
    event_free (&ev);
    area_destroy (&a);
}

static void expect_csv_error (const area_t *a, const char *name, const char *text, int line,
                              const char *what)
{
    char path[512], where[600];
    snprintf (path, sizeof path, "%s/%s", tmpdir, name);
    write_text (path, text);
    event_t ev;
    assert_int_equal (weather_csv (path, a, 0, 2, &ev, err, sizeof err), -1);
    snprintf (where, sizeof where, "%s:%d:", path, line);
    if (!strstr (err, where) || !strstr (err, what))
        fail_msg ("%s: got '%s', want '%s' and '%s'", name, err, where, what);
    assert_null (ev.gust);
}

static void test_csv_errors (void **state)
{
    (void) state;
    area_t *a = two_patches ();
    expect_csv_error (a, "dup.csv", "patch,hour,gust\n0,0,1\n1,0,1\n0,1,1\n0,0,2\n1,1,1\n", 5,
                      "duplicate row for patch 0 hour 0 (first at line 2)");
    expect_csv_error (a, "missing.csv", "patch,hour,gust\n0,0,1\n1,0,1\n1,1,1\n", 4,
                      "no row for patch 0 hour 1");
    expect_csv_error (a, "badnum.csv", "patch,hour,gust\n0,0,1\n1,0,fast\n", 3, "gust 'fast'");
    expect_csv_error (a, "negative.csv", "patch,hour,gust\n0,0,-1\n", 2, "gust '-1'");
    expect_csv_error (a, "nan.csv", "patch,hour,gust\n0,0,nan\n", 2, "gust 'nan'");
    expect_csv_error (a, "unknown.csv", "patch,hour,gust\n0,0,1\n7,0,1\n", 3, "unknown patch 7");
    expect_csv_error (a, "hour.csv", "patch,hour,gust\n0,2,1\n", 2, "hour 2 is outside");
    expect_csv_error (a, "header.csv", "patch,time,gust\n0,0,1\n", 1, "header");
    expect_csv_error (a, "fields.csv", "patch,hour,gust\n0,0\n", 2, "expected 3 fields");
    expect_csv_error (a, "stamp.csv", "patch,hour,gust\n0,1970-01-01T00:30Z,1\n", 2, "whole hour");
    expect_csv_error (a, "empty.csv", "", 0, "empty file");
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_hrrr_nearest_equals_grib_ls),
        cmocka_unit_test (test_hrrr_missing_fields),
        cmocka_unit_test (test_hrrr_patch_mapping),
        cmocka_unit_test (test_truncated_grib),
        cmocka_unit_test (test_synthetic_multi_message),
        cmocka_unit_test (test_synthetic_file_per_hour),
        cmocka_unit_test (test_synthetic_wind10),
        cmocka_unit_test (test_csv_good),
        cmocka_unit_test (test_csv_errors),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
