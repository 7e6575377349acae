/*
 * utc.c - UTC times without the C library's time zone machinery (utc.h).
 */
#include "utc.h"

#include <stdio.h>
#include <string.h>
#include <time.h>

int64_t utc_days_from_civil (int64_t y, int m, int d)
{
    y -= m <= 2;
    int64_t era = (y >= 0 ? y : y - 399) / 400;
    int64_t yoe = y - era * 400;
    int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
    int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

static int s_days_in_month (int y, int m)
{
    static const int mdays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    return mdays[m - 1] + (m == 2 && leap);
}

bool utc_valid (int y, int m, int d, int hh, int mi, int ss)
{
    if (y < 1000 || y > 9999 || m < 1 || m > 12 || d < 1 || d > s_days_in_month (y, m))
        return false;
    if (hh < 0 || hh > 23 || mi < 0 || mi > 59 || ss < 0 || ss > 60)
        return false;
    return ss < 60 || (hh == 23 && mi == 59);
}

int utc_from_civil (int y, int m, int d, int hh, int mi, int ss, int64_t *out)
{
    if (!utc_valid (y, m, d, hh, mi, ss))
        return -1;
    *out = utc_days_from_civil (y, m, d) * 86400 + (int64_t) hh * 3600 + (int64_t) mi * 60 + ss;
    return 0;
}

/* Exactly n decimal digits at *p, advancing *p; -1 when any is not one. */
static int s_digits (const char **p, int n)
{
    int v = 0;
    for (int i = 0; i < n; i++) {
        char c = (*p)[i];
        if (c < '0' || c > '9')
            return -1;
        v = v * 10 + (c - '0');
    }
    *p += n;
    return v;
}

/* The zone at *p: seconds east of UTC in *offset, or *has = false when
 * there is none. 0 / -1. */
static int s_zone (const char **p, bool *has, int64_t *offset)
{
    const char *s = *p;
    *has = false;
    *offset = 0;
    if (*s == 'Z' || *s == 'z') {
        *has = true;
        *p = s + 1;
        return 0;
    }
    if (*s != '+' && *s != '-')
        return 0;
    int sign = *s == '-' ? -1 : 1;
    s++;
    int oh = s_digits (&s, 2), om = 0;
    if (oh < 0 || oh > 23)
        return -1;
    if (*s == ':')
        s++, om = s_digits (&s, 2);
    else if (*s >= '0' && *s <= '9')
        om = s_digits (&s, 2);
    if (om < 0 || om > 59)
        return -1;
    *has = true;
    *offset = sign * ((int64_t) oh * 3600 + (int64_t) om * 60);
    *p = s;
    return 0;
}

int utc_parse (const char *s, unsigned flags, int64_t *out)
{
    if (!s || !out)
        return -1;
    const char *p = s;
    int y = s_digits (&p, 4);
    if (y < 0 || *p++ != '-')
        return -1;
    int m = s_digits (&p, 2);
    if (m < 0 || *p++ != '-')
        return -1;
    int d = s_digits (&p, 2);
    if (d < 0 || (*p != 'T' && *p != 't' && *p != ' '))
        return -1;
    p++;
    int hh = s_digits (&p, 2), mi = 0, ss = 0;
    if (hh < 0)
        return -1;
    if (*p == ':') {
        p++;
        if ((mi = s_digits (&p, 2)) < 0)
            return -1;
        if (*p == ':') {
            p++;
            if ((ss = s_digits (&p, 2)) < 0)
                return -1;
            if (*p == '.' || *p == ',') {
                p++;
                if (*p < '0' || *p > '9')
                    return -1;
                while (*p >= '0' && *p <= '9')
                    p++;
            }
        }
    }
    bool has_zone;
    int64_t offset;
    if (s_zone (&p, &has_zone, &offset) != 0 || *p != '\0')
        return -1;
    if (!has_zone && (flags & UTC_ZONE_REQUIRED))
        return -1;
    int64_t t;
    if (utc_from_civil (y, m, d, hh, mi, ss, &t) != 0)
        return -1;
    *out = t - offset;
    return 0;
}

int utc_find_compact (const char *text, int64_t *out)
{
    if (!text || !out)
        return -1;
    size_t n = strlen (text);
    for (size_t i = 0; i + 14 <= n; i++) {
        const char *p = text + i;
        if ((p[8] != 'T' && p[8] != 't') || (p[13] != 'Z' && p[13] != 'z'))
            continue;
        int y = s_digits (&p, 4), m = y < 0 ? -1 : s_digits (&p, 2);
        int d = m < 0 ? -1 : s_digits (&p, 2);
        p++; /* the T */
        int hh = d < 0 ? -1 : s_digits (&p, 2), mi = hh < 0 ? -1 : s_digits (&p, 2);
        if (mi >= 0 && utc_from_civil (y, m, d, hh, mi, 0, out) == 0)
            return 0;
    }
    return -1;
}

const char *utc_format (int64_t t, utc_form_t form, char *buf, size_t len)
{
    if (!buf || len == 0)
        return buf;
    time_t tt = (time_t) t;
    struct tm tm;
    size_t n = 0;
    if (gmtime_r (&tt, &tm)) {
        switch (form) {
        case UTC_ISO_SECONDS: n = strftime (buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm); break;
        case UTC_ISO_MINUTES: n = strftime (buf, len, "%Y-%m-%dT%H:%MZ", &tm); break;
        case UTC_SQL: n = strftime (buf, len, "%Y-%m-%d %H:%M:%S+00", &tm); break;
        case UTC_COMPACT_HOUR: n = strftime (buf, len, "%Y%m%dT%HZ", &tm); break;
        case UTC_COMPACT_MIN: n = strftime (buf, len, "%Y%m%dT%H%MZ", &tm); break;
        }
    }
    if (n == 0)
        buf[0] = '\0';
    return buf;
}

int64_t utc_floor_hour (int64_t t)
{
    int64_t q = t / 3600;
    if (t % 3600 < 0)
        q--;
    return q * 3600;
}
