/*
 * weather.h - real weather for an event: hourly gust series per weather
 * patch (MODEL.md section 2) from GRIB2 files read with eccodes, or from a
 * CSV table.
 *
 * The GRIB path works on any grid eccodes can iterate (HRRR's Lambert
 * conformal, regular lat/lon, ...). Each grid point stands for a cell: the
 * square of the grid spacing centred on the point, drawn axis-aligned in the
 * area's projected CRS (the grid is usually rotated a few degrees against
 * it; docs/import-weather.md quantifies this approximation). A patch gets
 * the area-weighted mean of the cells overlapping it, or the nearest cell
 * when the patch is smaller than a cell or contains no cell centre.
 *
 * Every function is self-contained: it opens its own eccodes handles and its
 * own PROJ context and keeps no state between calls, so callers on
 * different threads do not interfere. Errors are returned as -1 with a
 * message naming the file (and message, hour, patch or line) in err.
 */
#ifndef RESIL_WEATHER_H
#define RESIL_WEATHER_H

#include "area.h"
#include "study.h"
#include <stddef.h>
#include <stdint.h>

typedef enum {
    /* Surface wind gust: a message whose shortName is "gust" or "i10fg", or
     * whose paramId is 260065 (HRRR and GFS GUST). */
    WEATHER_GUST = 0,
    /* 10 m wind speed sqrt(u^2 + v^2) from the U and V components
     * (shortName "10u"/"10v", or "u"/"v" at heightAboveGround 10). The speed
     * is taken per grid point before mapping to patches, so a patch gets
     * the mean speed, not the speed of the mean vector. U and V may come in
     * separate files. */
    WEATHER_WIND10 = 1,
    /* Exactly the messages with a given shortName (e.g. "10u"); for tests
     * and for fields the two kinds above do not cover. */
    WEATHER_NAMED = 2
} weather_field_t;

/* "gust", "wind10", "named"; NULL when out of range. */
const char *weather_field_name (int field);
/* WEATHER_GUST for "gust", WEATHER_WIND10 for "wind10"; -1 otherwise. */
int weather_field_from_name (const char *name);

/* Builds the hourly patch gust series of an event window from GRIB files.
 *
 * paths[0..n-1] are read in order; a file may hold one hour or many
 * messages (hours, other fields). A message's valid time (eccodes
 * validityDate / validityTime, that is the reference time plus the forecast
 * step) places it in hour h = (valid - start_unix) / 3600; messages before
 * the window, after it, or not on a whole hour after start_unix are
 * ignored. Every hour 0..n_hours-1 must get exactly one message of the
 * field (for WEATHER_WIND10 one U and one V): a missing hour is an error
 * naming the missing hours, a second message for an hour an error naming
 * both files. A file holding no message of the asked field at all (for
 * WIND10: neither U nor V) is an error naming the file and the field, and
 * WIND10 without any V (or U) names the missing component. Every message
 * used must share the grid of the first one (md5GridSection).
 *
 * short_name is read only for WEATHER_NAMED (then it must be non-NULL).
 * area must be valid with at least one patch, in a projected CRS (srid)
 * that PROJ knows; the grid must cover every patch.
 *
 * On success *out (which must hold no arrays) gets start_unix, n_hours,
 * n_patches = area->n_patches, the gusts in m/s as [h * n_patches + p] and
 * no observed trajectory; its name is left empty for the caller. The caller
 * owns the arrays (event_free). On error *out holds no arrays. */
int weather_grib_files (const char *const *paths, size_t n, weather_field_t field,
                        const char *short_name, const area_t *area, int64_t start_unix,
                        uint32_t n_hours, event_t *out, char *err, size_t err_len);

/* Reads an event's patch gust series from a CSV file with the header
 * `patch,hour,gust` (case-insensitive, spaces around fields allowed, CRLF
 * accepted, blank lines skipped). patch is the 0-based patch index of area;
 * hour is either a 0-based integer hour of the window (0..n_hours-1, else
 * an error) or a time in utc.h's grammar, such as "YYYY-MM-DDTHH:MM[:SS][Z]"
 * (a space may replace the T; no zone means UTC, an offset is applied),
 * that must fall on a whole hour; timestamped rows outside
 * the window are ignored, like GRIB messages. gust is a finite number >= 0
 * in m/s. Every (patch, hour) of the window must appear exactly once.
 * Errors name path:line (a missing row names the end of the file and the
 * first missing pair). Output and ownership as weather_grib_files. */
int weather_csv (const char *path, const area_t *area, int64_t start_unix, uint32_t n_hours,
                 event_t *out, char *err, size_t err_len);

/* The value of a field at the grid point nearest (lat, lon) in degrees, in
 * the first message of the file that holds the field (for WEATHER_WIND10,
 * the speed from the first U message and the V message of the same valid
 * time, both in this file), with the grid
 * point's own latitude and longitude (as eccodes reports them: longitudes
 * may be in 0..360). The point is the nearest of the four eccodes
 * codes_grib_nearest_find returns, the first on ties: the same point
 * `grib_ls -l LAT,LON` chooses. grid_lat / grid_lon may be NULL. 0 / -1. */
int weather_value_nearest (const char *grib_path, weather_field_t field, const char *short_name,
                           double lat, double lon, double *value, double *grid_lat,
                           double *grid_lon, char *err, size_t err_len);

#endif
