/*
 * survey.h - a customer survey's points read from CSV, for `resil import
 * survey` (docs/import.md): where each respondent is and what they
 * answered, before db_import.h stores them and joins them to feeders.
 *
 * The file has a header row naming the coordinate columns - lon,lat (or
 * longitude,latitude: WGS 84 degrees) or else x,y (the area's SRID) - and
 * the response column, matched case-insensitively; then one point per row,
 * every row with as many fields as the header. Fields are separated by
 * commas without quoting (the columns are numbers and plain names) and
 * trimmed of spaces; blank lines are skipped. The three columns read must
 * hold finite numbers, and lon/lat must lie in [-180, 180] x [-90, 90].
 */
#ifndef RESIL_SURVEY_H
#define RESIL_SURVEY_H

#include <stdbool.h>
#include <stddef.h>

/* The points of a survey, x[i], y[i] and response r[i] for i < n; geo is
 * true when x, y are lon/lat. A zeroed survey_t is empty. */
typedef struct {
    size_t n;
    double *x, *y, *r;
    bool geo;
    size_t cap_x, cap_y, cap_r; /* private */
} survey_t;

/* Reads the survey CSV at path with response column resp_col into *out
 * (zeroed first). Returns 0, or -1 with "PATH:LINE: reason" (or "PATH:
 * reason") in err; the caller frees *out with survey_free either way. */
int survey_read_csv (const char *path, const char *resp_col, survey_t *out, char *err,
                     size_t err_len);

/* Frees the points and leaves an empty survey. */
void survey_free (survey_t *s);

#endif
