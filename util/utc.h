/*
 * utc.h - the project's one clock: UTC times as int64 unix seconds, parsed
 * and printed with one set of rules and no dependence on the process's
 * time zone or locale (no mktime, no TZ).
 *
 * The grammar utc_parse accepts (RFC 3339 with the relaxations ISO 8601
 * users write by hand):
 *
 *     YYYY-MM-DD (T|t|' ') HH [:MM [:SS [(.|,)fraction]]] [zone]
 *     zone = Z | z | (+|-)HH:MM | (+|-)HHMM | (+|-)HH
 *
 * Dates are proleptic Gregorian, years 1000-9999; the day must exist in
 * its month (31 April and 29 February 2023 are refused, 29 February 2024
 * is accepted). Hours 00-23, minutes 00-59, seconds 00-59, and 60 only as
 * the leap second 23:59:60, which unix time cannot tell from the next
 * day's 00:00:00 and so reads as that. Fractions of a second are accepted
 * and dropped. A missing zone means UTC unless the caller asks for one
 * (UTC_ZONE_REQUIRED), as readers of other people's records should: a time
 * without an offset means what its writer's clock said.
 */
#ifndef RESIL_UTC_H
#define RESIL_UTC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

enum {
    UTC_ZONE_REQUIRED = 1 << 0, /* refuse a time with no Z or offset */
};

/* Parses s (the whole string; no surrounding spaces) into *out. Returns 0,
 * or -1 with *out untouched when s does not follow the grammar above. */
int utc_parse (const char *s, unsigned flags, int64_t *out);

/* True when (y, m, d, hh, mi, ss) is a time the grammar above accepts. */
bool utc_valid (int y, int m, int d, int hh, int mi, int ss);

/* Unix seconds of a valid civil UTC time (utc_valid), 0 / -1. */
int utc_from_civil (int y, int m, int d, int hh, int mi, int ss, int64_t *out);

/* Days from 1970-01-01 to a proleptic Gregorian date (H. Hinnant's
 * days_from_civil); any y, m in 1..12, d in 1..31. */
int64_t utc_days_from_civil (int64_t y, int m, int d);

/* Finds the first YYYYMMDDTHHMMZ (the UTC_COMPACT_MIN form below, T and Z
 * in either case) in text that is a valid time, as a time written into a
 * file name ("outages_20230824T2115Z.geojson") is found again. 0 with *out
 * set, or -1 when text holds none. */
int utc_find_compact (const char *text, int64_t *out);

/* The forms the project writes a time in. */
typedef enum {
    UTC_ISO_SECONDS,  /* 2023-03-03T05:00:00Z */
    UTC_ISO_MINUTES,  /* 2023-03-03T05:00Z */
    UTC_SQL,          /* 2023-03-03 05:00:00+00, timestamptz text for COPY */
    UTC_COMPACT_HOUR, /* 20230303T05Z, for file names */
    UTC_COMPACT_MIN,  /* 20230303T0500Z, for file names */
} utc_form_t;

/* Writes t in the given form into buf (always NUL-terminated; empty when
 * len is too small). Returns buf. */
const char *utc_format (int64_t t, utc_form_t form, char *buf, size_t len);

/* t rounded down to the hour (also for times before 1970). */
int64_t utc_floor_hour (int64_t t);

#endif
