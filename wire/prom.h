/*
 * prom.h - Prometheus text metrics of a program, served over HTTP on an
 * optional --metrics ADDR (libmicrohttpd, its own thread).
 *
 * The program owns a prom_t, declares its families once and sets their
 * samples from its own loop (a counter is set to its running total, a gauge
 * to its value); the HTTP thread renders what was last set. Every call is
 * safe from any thread (one mutex); the program's loop never waits on a
 * scrape longer than a render takes.
 */
#ifndef RESIL_PROM_H
#define RESIL_PROM_H

#include <stddef.h>

typedef struct prom_t prom_t;

typedef enum { PROM_COUNTER, PROM_GAUGE } prom_type_t;

/* One family, for the tables a program declares (prom_start). */
typedef struct {
    const char *name;
    prom_type_t type;
    const char *help;
} prom_family_t;

/* A new, empty registry, or NULL when out of memory. */
prom_t *prom_new (void);

/* Stops serving (if it does) and frees everything; *self_p NULL after. */
void prom_destroy (prom_t **self_p);

/* Declares family name (Prometheus rules: [a-zA-Z_:][a-zA-Z0-9_:]*) with
 * its type and help line. 0, or -1 for a bad name or out of memory. */
int prom_declare (prom_t *self, const char *name, prom_type_t type, const char *help);

/* Sets the sample of family name with the label label_name="label_value"
 * (both NULL: the family's one unlabelled sample) to v. The value is
 * escaped as the exposition format requires. A family not declared is
 * ignored. */
void prom_set (prom_t *self, const char *name, const char *label_name,
                  const char *label_value, double v);

/* Drops every sample of family name (for labelled samples whose label is
 * gone, such as a worker that left). */
void prom_clear (prom_t *self, const char *name);

/* The exposition text ("# HELP", "# TYPE" and samples, families in
 * declaration order). Caller frees; NULL when out of memory. */
char *prom_render (prom_t *self);

/* Serves GET /metrics (and /) on addr, "HOST:PORT" or ":PORT" (every
 * interface), from a thread of libmicrohttpd's. 0, or -1 with the reason
 * in err (bad address, port in use). */
int prom_serve (prom_t *self, const char *addr, char *err, size_t err_len);

/* What a program's --metrics ADDR needs: a registry with the n families
 * declared, served on addr (logged). NULL with the reason in err. */
prom_t *prom_start (const prom_family_t *families, size_t n, const char *addr, char *err,
                    size_t err_len);

#endif
