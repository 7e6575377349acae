/*
 * log.c - one-line structured logs on stderr (see log.h).
 *
 * Lines are written with a single fprintf under flockfile so that the
 * actor threads of an in-process run never interleave within a line.
 */
#include "log.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

static char s_prog[32] = "resil";
static log_level_t s_min = RLOG_INFO;

static const char *s_level_name (log_level_t l)
{
    switch (l) {
    case RLOG_DEBUG: return "debug";
    case RLOG_INFO: return "info";
    case RLOG_WARN: return "warn";
    default: return "error";
    }
}

void log_init (const char *prog, log_level_t min_level)
{
    if (prog) {
        strncpy (s_prog, prog, sizeof s_prog - 1);
        s_prog[sizeof s_prog - 1] = '\0';
    }
    s_min = min_level;
}

void log_msg (log_level_t level, const char *msg, const char *fmt, ...)
{
    if (level < s_min)
        return;
    struct timespec ts;
    clock_gettime (CLOCK_REALTIME, &ts);
    struct tm tm;
    gmtime_r (&ts.tv_sec, &tm);
    char stamp[40];
    strftime (stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);

    char tail[1024] = "";
    if (fmt) {
        va_list ap;
        va_start (ap, fmt);
        vsnprintf (tail, sizeof tail, fmt, ap);
        va_end (ap);
    }
    /* Quotes inside msg would break the key=value form; replace them. */
    char clean[512];
    size_t i = 0;
    for (; msg && msg[i] && i < sizeof clean - 1; i++)
        clean[i] = (msg[i] == '"' || msg[i] == '\n') ? '\'' : msg[i];
    clean[i] = '\0';

    flockfile (stderr);
    fprintf (stderr, "%s.%03ldZ level=%s prog=%s msg=\"%s\"%s%s\n", stamp,
             ts.tv_nsec / 1000000L, s_level_name (level), s_prog, clean,
             tail[0] ? " " : "", tail);
    funlockfile (stderr);
}
