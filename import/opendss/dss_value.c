/*
 * dss_value.c - reads OpenDSS property values and names (dss_value.h): numbers
 * (in-line RPN and array values included), booleans, length units, lists,
 * "Class.Name" references and the overhead/underground evidence a name or a
 * linetype carries.
 */
#include "dss_value.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void dss_lower (char *dst, size_t len, const char *src)
{
    size_t i = 0;
    for (; src[i] && i + 1 < len; i++)
        dst[i] = (char) tolower ((unsigned char) src[i]);
    dst[i] = '\0';
}

/* A plain number as Pascal's Val reads it: decimal, optional exponent, the
 * whole text (no hexadecimal floats, "inf" or "nan" as strtod would take). */
static int s_val (const char *s, double *out)
{
    if (!*s || strpbrk (s, "xXnN"))
        return -1;
    char *end;
    double v = strtod (s, &end);
    if (end == s || *end || !isfinite (v))
        return -1;
    *out = v;
    return 0;
}

/* OpenDSS's in-line RPN calculator (ParserDel.pas ProcessRPNCommand, RPN.pas):
 * a ten-register stack whose X register is the result; a number is entered
 * into X (the stack rolls up); angles are in degrees. "(8 1000 /)" is 0.008,
 * "(2 pi *)" 6.283. */
#define RPN_DEPTH 10
static void s_roll_up (double *st)
{
    memmove (st + 1, st, (RPN_DEPTH - 1) * sizeof *st);
}

static void s_roll_dn (double *st)
{
    memmove (st, st + 1, (RPN_DEPTH - 1) * sizeof *st);
    st[RPN_DEPTH - 1] = 0;
}

static int s_rpn (const char *text, double *out)
{
    double st[RPN_DEPTH] = {0};
    const double deg = M_PI / 180.0;
    char buf[512];
    snprintf (buf, sizeof buf, "%s", text);
    for (char *tok = strtok (buf, " \t,="); tok; tok = strtok (NULL, " \t,=")) {
        double v;
        if (s_val (tok, &v) == 0) {
            s_roll_up (st);
            st[0] = v;
            continue;
        }
        char op[16];
        dss_lower (op, sizeof op, tok);
        double x = st[0], y = st[1];
        int binary = 1;
        if (!strcmp (op, "+"))
            st[1] = y + x;
        else if (!strcmp (op, "-"))
            st[1] = y - x;
        else if (!strcmp (op, "*"))
            st[1] = y * x;
        else if (!strcmp (op, "/"))
            st[1] = y / x;
        else if (!strcmp (op, "^"))
            st[1] = pow (y, x);
        else if (!strcmp (op, "atan2"))
            st[1] = atan2 (y, x) / deg;
        else {
            binary = 0;
            if (!strcmp (op, "sqrt"))
                st[0] = sqrt (x);
            else if (!strcmp (op, "sqr"))
                st[0] = x * x;
            else if (!strcmp (op, "sin"))
                st[0] = sin (x * deg);
            else if (!strcmp (op, "cos"))
                st[0] = cos (x * deg);
            else if (!strcmp (op, "tan"))
                st[0] = tan (x * deg);
            else if (!strcmp (op, "asin"))
                st[0] = asin (x) / deg;
            else if (!strcmp (op, "acos"))
                st[0] = acos (x) / deg;
            else if (!strcmp (op, "atan"))
                st[0] = atan (x) / deg;
            else if (!strcmp (op, "ln"))
                st[0] = log (x);
            else if (!strcmp (op, "log10"))
                st[0] = log10 (x);
            else if (!strcmp (op, "exp"))
                st[0] = exp (x);
            else if (!strcmp (op, "inv"))
                st[0] = 1.0 / x;
            else if (!strcmp (op, "pi")) {
                s_roll_up (st);
                st[0] = M_PI;
            } else if (!strcmp (op, "swap")) {
                st[0] = y;
                st[1] = x;
            } else if (!strcmp (op, "rollup"))
                s_roll_up (st);
            else if (!strcmp (op, "rolldn"))
                s_roll_dn (st);
            else
                return -1;
        }
        if (binary)
            s_roll_dn (st);
    }
    *out = st[0];
    return 0;
}

int dss_value_num (const dss_param_t *p, double *out)
{
    const char *s = p->value;
    while (*s == ' ' || *s == '\t')
        s++;
    /* A quoted or bracketed number is in-line RPN, whichever quote. */
    if (p->group)
        return s_rpn (s, out) == 0 && isfinite (*out) ? 0 : -1;
    return s_val (s, out);
}

int dss_value_first (const dss_param_t *p, double *out)
{
    char list[1][128];
    if (dss_split_list (p->value, list, 1) < 1)
        return -1;
    dss_param_t q = {.name = NULL, .value = list[0], .group = 0};
    return dss_value_num (&q, out);
}

int dss_value_bool (const char *v)
{
    /* OpenDSS's InterpretYesNo: the first letter y or t is yes, anything
     * else no ("enabled=1" disables, as in OpenDSS). */
    char c = (char) tolower ((unsigned char) v[0]);
    return c == 'y' || c == 't';
}

/* Metres per OpenDSS length unit; 0 for "none", -1 when unknown. */
double dss_unit_m (const char *u)
{
    /* OpenDSS's GetUnitsCode: the first two letters decide ("metres" is m,
     * "kms" km), "m" alone is metres; metres per unit as OpenDSS converts. */
    static const struct { const char *two; double m; } units[] = {
        {"no", 0.0},   {"mi", 1609.3}, {"kf", 304.8},  {"km", 1000.0}, {"me", 1.0},
        {"ft", 0.3048}, {"in", 0.0254}, {"cm", 0.01},  {"mm", 0.001}};
    if (strcasecmp (u, "m") == 0)
        return 1.0;
    if (strlen (u) < 2)
        return -1.0;
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strncasecmp (u, units[i].two, 2) == 0)
            return units[i].m;
    return -1.0;
}

/* Overhead/underground from a name such as "OH-3X_477AAC" or "UG-1C1/0ALURD":
 * its alphanumeric words, see docs/import-opendss.md. */
int dss_ug_from_name (const char *name)
{
    char w[64];
    const char *p = name;
    int verdict = -1;
    while (*p) {
        while (*p && !isalnum ((unsigned char) *p))
            p++;
        size_t n = 0;
        while (*p && isalnum ((unsigned char) *p)) {
            if (n + 1 < sizeof w)
                w[n++] = (char) tolower ((unsigned char) *p);
            p++;
        }
        w[n] = '\0';
        if (!n)
            continue;
        if (strncmp (w, "ug", 2) == 0 || strncmp (w, "urd", 3) == 0 || strcmp (w, "cn") == 0
            || strcmp (w, "ts") == 0 || strstr (w, "cable") || strstr (w, "underground"))
            return 1;
        if (strcmp (w, "oh") == 0 || strncmp (w, "ohd", 3) == 0 || strstr (w, "overhead"))
            verdict = 0;
    }
    return verdict;
}

int dss_ug_from_linetype (const char *v)
{
    if (strncasecmp (v, "ug", 2) == 0)
        return 1;
    if (strcasecmp (v, "oh") == 0)
        return 0;
    return -1;
}

int dss_in_list (const char *const *list, const char *w)
{
    for (int i = 0; list[i]; i++)
        if (strcmp (list[i], w) == 0)
            return i;
    return -1;
}

/* Splits "Class.Name" (lower-cases the class into cls). -1 without a dot. */
int dss_split_ref (const char *ref, char *cls, size_t cls_len, const char **name)
{
    const char *dot = strchr (ref, '.');
    if (!dot || dot == ref || !dot[1])
        return -1;
    size_t n = (size_t) (dot - ref);
    if (n >= cls_len)
        n = cls_len - 1;
    for (size_t i = 0; i < n; i++)
        cls[i] = (char) tolower ((unsigned char) ref[i]);
    cls[n] = '\0';
    *name = dot + 1;
    return 0;
}

/* Fills arr from a list value "[a b c]" / "(a, b)"; returns the count. */
int dss_split_list (const char *v, char out[][128], int max)
{
    int n = 0;
    const char *p = v;
    while (*p && n < max) {
        while (*p && (*p == ' ' || *p == '\t' || *p == ',' || *p == '|'))
            p++;
        if (!*p)
            break;
        size_t k = 0;
        while (*p && *p != ' ' && *p != '\t' && *p != ',' && *p != '|') {
            if (k + 1 < 128)
                out[n][k++] = *p;
            p++;
        }
        out[n][k] = '\0';
        n++;
    }
    return n;
}
