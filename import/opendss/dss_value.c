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

/* OpenDSS's in-line RPN: "(8 1000 /)" is 0.008. */
static int s_rpn (const char *text, double *out)
{
    double st[32];
    int sp = 0;
    char buf[256];
    snprintf (buf, sizeof buf, "%s", text);
    for (char *tok = strtok (buf, " \t,"); tok; tok = strtok (NULL, " \t,")) {
        char *end;
        double v = strtod (tok, &end);
        if (end != tok && *end == '\0') {
            if (sp == 32)
                return -1;
            st[sp++] = v;
            continue;
        }
        if (strlen (tok) == 1 && strchr ("+-*/^", tok[0])) {
            if (sp < 2)
                return -1;
            double b = st[--sp], a = st[--sp];
            switch (tok[0]) {
            case '+': v = a + b; break;
            case '-': v = a - b; break;
            case '*': v = a * b; break;
            case '/': v = a / b; break;
            default: v = pow (a, b); break;
            }
            st[sp++] = v;
        } else if (strcasecmp (tok, "sqrt") == 0 && sp >= 1)
            st[sp - 1] = sqrt (st[sp - 1]);
        else if (strcasecmp (tok, "sqr") == 0 && sp >= 1)
            st[sp - 1] = st[sp - 1] * st[sp - 1];
        else
            return -1;
    }
    if (sp != 1 || !isfinite (st[0]))
        return -1;
    *out = st[sp - 1];
    return 0;
}

int dss_value_num (const dss_param_t *p, double *out)
{
    if ((p->group == '(' || p->group == '{') && s_rpn (p->value, out) == 0)
        return 0;
    const char *s = p->value;
    while (*s == ' ' || *s == '\t')
        s++;
    char *end;
    double v = strtod (s, &end);
    if (end == s || !isfinite (v))
        return -1;
    while (*end == ' ' || *end == '\t')
        end++;
    /* An array's first element is its value ("[236]", "[0.1 | ...]"). */
    if (*end && !(p->group && (*end == '|' || *end == ',' || isdigit ((unsigned char) *end)
                               || *end == '-' || *end == '.')))
        return -1;
    *out = v;
    return 0;
}

int dss_value_bool (const char *v)
{
    char c = (char) tolower ((unsigned char) v[0]);
    if (c == 'y' || c == 't' || c == '1')
        return 1;
    if (c == 'n' || c == 'f' || c == '0')
        return 0;
    return -1;
}

/* Metres per OpenDSS length unit; 0 for "none", -1 when unknown. */
double dss_unit_m (const char *u)
{
    static const struct { const char *name; double m; } units[] = {
        {"none", 0.0}, {"mi", 1609.344}, {"mile", 1609.344}, {"miles", 1609.344},
        {"kft", 304.8}, {"km", 1000.0}, {"m", 1.0}, {"meter", 1.0}, {"meters", 1.0},
        {"metre", 1.0}, {"ft", 0.3048}, {"feet", 0.3048}, {"foot", 0.3048}, {"in", 0.0254},
        {"inch", 0.0254}, {"cm", 0.01}, {"mm", 0.001}};
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strcasecmp (u, units[i].name) == 0)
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
