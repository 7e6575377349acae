/*
 * survey.c - survey points from CSV (survey.h).
 */
#include "survey.h"
#include "errmsg.h"
#include "fileio.h"
#include "vec.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define MAX_FIELDS 64

void survey_free (survey_t *s)
{
    free (s->x);
    free (s->y);
    free (s->r);
    memset (s, 0, sizeof *s);
}

static int s_add (survey_t *s, double x, double y, double r)
{
    if (VEC_RESERVE (s->x, s->cap_x, s->n + 1) != 0 || VEC_RESERVE (s->y, s->cap_y, s->n + 1) != 0
        || VEC_RESERVE (s->r, s->cap_r, s->n + 1) != 0)
        return -1;
    s->x[s->n] = x, s->y[s->n] = y, s->r[s->n] = r;
    s->n++;
    return 0;
}

/* Splits a line in place on commas (no quoting); trims spaces. Returns the
 * field count (at most max). */
static int s_split_csv (char *line, char **f, int max)
{
    int n = 0;
    line[strcspn (line, "\r\n")] = '\0';
    char *s = line;
    while (n < max) {
        char *e = strchr (s, ',');
        if (e)
            *e = '\0';
        while (isspace ((unsigned char) *s))
            s++;
        size_t len = strlen (s);
        while (len > 0 && isspace ((unsigned char) s[len - 1]))
            s[--len] = '\0';
        f[n++] = s;
        if (!e)
            break;
        s = e + 1;
    }
    return n;
}

/* The field named a (or b, when not NULL), case-insensitively; -1 if none. */
static int s_col_index (char **f, int n, const char *a, const char *b)
{
    for (int i = 0; i < n; i++)
        if (!strcasecmp (f[i], a) || (b && !strcasecmp (f[i], b)))
            return i;
    return -1;
}

/* The next line of the buffer at *p (NUL-terminated in place), or NULL
 * after the last; *ln counts lines. */
static char *s_next_line (char **p, int *ln)
{
    char *line = *p;
    if (!*line)
        return NULL;
    char *nl = strchr (line, '\n');
    if (nl) {
        *nl = '\0';
        *p = nl + 1;
    } else
        *p = line + strlen (line);
    (*ln)++;
    return line;
}

static bool s_blank (const char *line)
{
    return line[strspn (line, " \t\r\n")] == '\0';
}

/* The columns of the survey: x (lon), y (lat) and the response, from the
 * header's fields. 0, or -1 when one is missing. */
typedef struct {
    int nf, ix, iy, ir;
} columns_t;

static int s_columns (char *line, const char *resp_col, columns_t *c, bool *geo)
{
    char *fld[MAX_FIELDS];
    c->nf = s_split_csv (line, fld, MAX_FIELDS);
    c->ix = s_col_index (fld, c->nf, "lon", "longitude");
    c->iy = s_col_index (fld, c->nf, "lat", "latitude");
    *geo = c->ix >= 0 && c->iy >= 0;
    if (!*geo) {
        c->ix = s_col_index (fld, c->nf, "x", NULL);
        c->iy = s_col_index (fld, c->nf, "y", NULL);
    }
    c->ir = s_col_index (fld, c->nf, resp_col, NULL);
    return c->ix >= 0 && c->iy >= 0 && c->ir >= 0 ? 0 : -1;
}

/* One data row into the survey. 0 / -1. */
static int s_row (const char *path, int ln, char *line, const columns_t *c, survey_t *out,
                  char *err, size_t err_len)
{
    char *fld[MAX_FIELDS];
    int n = s_split_csv (line, fld, MAX_FIELDS);
    if (n != c->nf)
        return err_fail (err, err_len, "%s:%d: %d fields, the header has %d", path, ln, n, c->nf);
    double v[3];
    int idx[3] = {c->ix, c->iy, c->ir};
    for (int k = 0; k < 3; k++) {
        char *end;
        errno = 0;
        v[k] = strtod (fld[idx[k]], &end);
        if (end == fld[idx[k]] || *end || errno == ERANGE || !isfinite (v[k]))
            return err_fail (err, err_len, "%s:%d: \"%s\" is not a finite number", path, ln,
                             fld[idx[k]]);
    }
    if (out->geo && (fabs (v[0]) > 180 || fabs (v[1]) > 90))
        return err_fail (err, err_len, "%s:%d: lon %g, lat %g is not a WGS 84 position", path,
                         ln, v[0], v[1]);
    if (s_add (out, v[0], v[1], v[2]) != 0)
        return err_fail (err, err_len, "%s: out of memory", path);
    return 0;
}

int survey_read_csv (const char *path, const char *resp_col, survey_t *out, char *err,
                     size_t err_len)
{
    memset (out, 0, sizeof *out);
    char *buf = file_read (path, NULL, err, err_len);
    if (!buf)
        return -1;
    char *p = buf, *line;
    int ln = 0, rc = -1;
    columns_t c = {0};
    while ((line = s_next_line (&p, &ln)) && s_blank (line))
        ;
    if (!line || s_columns (line, resp_col, &c, &out->geo) != 0) {
        err_set (err, err_len, "%s:%d: the header must name lon,lat (or x,y) and the response "
                 "column \"%s\"", path, ln ? ln : 1, resp_col);
        goto done;
    }
    while ((line = s_next_line (&p, &ln)))
        if (!s_blank (line) && s_row (path, ln, line, &c, out, err, err_len) != 0)
            goto done;
    if (out->n == 0) {
        err_set (err, err_len, "%s: no survey points after the header", path);
        goto done;
    }
    rc = 0;
done:
    free (buf);
    return rc;
}
