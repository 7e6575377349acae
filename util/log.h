/*
 * log.h - one-line structured logs on stderr.
 *
 *   2026-12-14T22:10:03.123Z level=info prog=broker msg="unit issued" unit=17 worker=host:123
 *
 * log_msg takes a printf format for the key=value tail. The program name
 * and minimum level are process-wide settings made once in main().
 */
#ifndef RESIL_LOG_H
#define RESIL_LOG_H

/* Prefixed: <syslog.h> (pulled in by czmq.h) defines LOG_DEBUG, LOG_INFO... */
typedef enum { RLOG_DEBUG = 0, RLOG_INFO = 1, RLOG_WARN = 2, RLOG_ERROR = 3 } log_level_t;

void log_init (const char *prog, log_level_t min_level);
/* msg is the human sentence; fmt (may be NULL) formats extra key=value pairs. */
void log_msg (log_level_t level, const char *msg, const char *fmt, ...)
    __attribute__ ((format (printf, 3, 4)));

#define log_info(msg, ...) log_msg (RLOG_INFO, msg, __VA_ARGS__)
#define log_warn(msg, ...) log_msg (RLOG_WARN, msg, __VA_ARGS__)
#define log_error(msg, ...) log_msg (RLOG_ERROR, msg, __VA_ARGS__)
#define log_debug(msg, ...) log_msg (RLOG_DEBUG, msg, __VA_ARGS__)

/* Whether the n-th (1-based) occurrence of an event that may repeat without
 * bound (a refused forgery, say) is worth a log line: the first 16, then
 * every power of two, so that a flood of them cannot flood the log while
 * the running count still shows. */
static inline int log_sampled (unsigned long long n)
{
    return n <= 16 || (n & (n - 1)) == 0;
}

#endif
