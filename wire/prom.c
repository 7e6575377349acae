/*
 * prom.c - Prometheus text metrics over HTTP (see prom.h).
 */
#include "prom.h"

#include "errmsg.h"
#include "log.h"
#include "sbuf.h"

#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <microhttpd.h>
#include <netdb.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char *label;              /* the label pair as rendered ("" for none) */
    double v;
} sample_t;

typedef struct {
    char name[96];
    prom_type_t type;
    char *help;
    sample_t *samples;
    size_t n, cap;
} family_t;

struct prom_t {
    pthread_mutex_t mu;
    family_t *fam;
    size_t n, cap;
    struct MHD_Daemon *httpd;
};

prom_t *prom_new (void)
{
    prom_t *self = calloc (1, sizeof *self);
    if (self && pthread_mutex_init (&self->mu, NULL) != 0) {
        free (self);
        self = NULL;
    }
    return self;
}

void prom_destroy (prom_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    prom_t *self = *self_p;
    if (self->httpd)
        MHD_stop_daemon (self->httpd);
    for (size_t i = 0; i < self->n; i++) {
        for (size_t k = 0; k < self->fam[i].n; k++)
            free (self->fam[i].samples[k].label);
        free (self->fam[i].samples);
        free (self->fam[i].help);
    }
    free (self->fam);
    pthread_mutex_destroy (&self->mu);
    free (self);
    *self_p = NULL;
}

static bool s_name_ok (const char *name)
{
    if (!name || !*name || strlen (name) >= 96)
        return false;
    for (const char *c = name; *c; c++) {
        bool alpha = (*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || *c == '_' || *c == ':';
        if (!alpha && !(c > name && *c >= '0' && *c <= '9'))
            return false;
    }
    return true;
}

static family_t *s_find (prom_t *self, const char *name)
{
    for (size_t i = 0; i < self->n; i++)
        if (strcmp (self->fam[i].name, name) == 0)
            return &self->fam[i];
    return NULL;
}

int prom_declare (prom_t *self, const char *name, prom_type_t type, const char *help)
{
    if (!self || !s_name_ok (name))
        return -1;
    pthread_mutex_lock (&self->mu);
    int rc = 0;
    if (!s_find (self, name)) {
        if (self->n == self->cap) {
            size_t cap = self->cap ? 2 * self->cap : 16;
            family_t *f = realloc (self->fam, cap * sizeof *f);
            if (!f)
                rc = -1;
            else {
                self->fam = f;
                self->cap = cap;
            }
        }
        if (rc == 0) {
            family_t *f = &self->fam[self->n];
            memset (f, 0, sizeof *f);
            snprintf (f->name, sizeof f->name, "%s", name);
            f->type = type;
            f->help = strdup (help ? help : "");
            if (!f->help)
                rc = -1;
            else
                self->n++;
        }
    }
    pthread_mutex_unlock (&self->mu);
    return rc;
}

/* label_name="escaped value" (backslash, quote and newline escaped), or ""
 * for none. Caller frees. */
static char *s_label (const char *label_name, const char *label_value)
{
    if (!label_name || !label_value)
        return strdup ("");
    size_t n = strlen (label_name) + 2 * strlen (label_value) + 4;
    char *out = malloc (n), *o = out;
    if (!out)
        return NULL;
    o += sprintf (o, "%s=\"", label_name);
    for (const char *c = label_value; *c; c++) {
        if (*c == '\\' || *c == '"') {
            *o++ = '\\';
            *o++ = *c;
        }
        else if (*c == '\n') {
            *o++ = '\\';
            *o++ = 'n';
        }
        else
            *o++ = *c;
    }
    *o++ = '"';
    *o = '\0';
    return out;
}

void prom_set (prom_t *self, const char *name, const char *label_name,
                  const char *label_value, double v)
{
    if (!self)
        return;
    char *label = s_label (label_name, label_value);
    if (!label)
        return;
    pthread_mutex_lock (&self->mu);
    family_t *f = s_find (self, name);
    sample_t *s = NULL;
    for (size_t k = 0; f && k < f->n && !s; k++)
        if (strcmp (f->samples[k].label, label) == 0)
            s = &f->samples[k];
    if (f && !s) {
        if (f->n == f->cap) {
            size_t cap = f->cap ? 2 * f->cap : 4;
            sample_t *grown = realloc (f->samples, cap * sizeof *grown);
            if (grown) {
                f->samples = grown;
                f->cap = cap;
            }
        }
        if (f->n < f->cap) {
            s = &f->samples[f->n++];
            s->label = label;
            label = NULL;
        }
    }
    if (s)
        s->v = v;
    pthread_mutex_unlock (&self->mu);
    free (label);
}

void prom_clear (prom_t *self, const char *name)
{
    if (!self)
        return;
    pthread_mutex_lock (&self->mu);
    family_t *f = s_find (self, name);
    for (size_t k = 0; f && k < f->n; k++)
        free (f->samples[k].label);
    if (f)
        f->n = 0;
    pthread_mutex_unlock (&self->mu);
}

static void s_value (sbuf_t *b, double v)
{
    char buf[40];
    if (isnan (v))
        snprintf (buf, sizeof buf, "NaN");
    else if (isinf (v))
        snprintf (buf, sizeof buf, v > 0 ? "+Inf" : "-Inf");
    else if (v == floor (v) && fabs (v) < 1e15)
        snprintf (buf, sizeof buf, "%.0f", v);
    else
        snprintf (buf, sizeof buf, "%.17g", v);
    sbuf_printf (b, "%s", buf);
}

char *prom_render (prom_t *self)
{
    if (!self)
        return NULL;
    sbuf_t b = {0};
    pthread_mutex_lock (&self->mu);
    for (size_t i = 0; i < self->n; i++) {
        const family_t *f = &self->fam[i];
        sbuf_printf (&b, "# HELP %s %s\n# TYPE %s %s\n", f->name, f->help, f->name,
                     f->type == PROM_COUNTER ? "counter" : "gauge");
        for (size_t k = 0; k < f->n; k++) {
            const sample_t *s = &f->samples[k];
            if (*s->label)
                sbuf_printf (&b, "%s{%s} ", f->name, s->label);
            else
                sbuf_printf (&b, "%s ", f->name);
            s_value (&b, s->v);
            sbuf_printf (&b, "\n");
        }
    }
    pthread_mutex_unlock (&self->mu);
    if (b.failed || !b.data) {
        sbuf_free (&b);
        return b.failed ? NULL : strdup ("");
    }
    return b.data; /* the caller frees it */
}

static enum MHD_Result s_answer (void *cls, struct MHD_Connection *conn, const char *url,
                                 const char *method, const char *version,
                                 const char *upload_data, size_t *upload_data_size,
                                 void **con_cls)
{
    (void) version;
    (void) upload_data;
    (void) upload_data_size;
    (void) con_cls;
    prom_t *self = cls;
    struct MHD_Response *resp;
    unsigned status;
    if (strcmp (method, "GET") != 0 && strcmp (method, "HEAD") != 0) {
        static const char msg[] = "only GET\n";
        resp = MHD_create_response_from_buffer (sizeof msg - 1, (void *) (uintptr_t) msg,
                                                MHD_RESPMEM_PERSISTENT);
        status = MHD_HTTP_METHOD_NOT_ALLOWED;
    }
    else if (strcmp (url, "/metrics") != 0 && strcmp (url, "/") != 0) {
        static const char msg[] = "not found: the metrics are at /metrics\n";
        resp = MHD_create_response_from_buffer (sizeof msg - 1, (void *) (uintptr_t) msg,
                                                MHD_RESPMEM_PERSISTENT);
        status = MHD_HTTP_NOT_FOUND;
    }
    else {
        char *text = prom_render (self);
        if (!text)
            return MHD_NO;
        resp = MHD_create_response_from_buffer (strlen (text), text, MHD_RESPMEM_MUST_FREE);
        status = MHD_HTTP_OK;
        if (resp)
            MHD_add_response_header (resp, "Content-Type", "text/plain; version=0.0.4");
        else
            free (text);
    }
    if (!resp)
        return MHD_NO;
    enum MHD_Result r = MHD_queue_response (conn, status, resp);
    MHD_destroy_response (resp);
    return r;
}

int prom_serve (prom_t *self, const char *addr, char *err, size_t err_len)
{
    if (!self || !addr)
        return err_fail (err, err_len, "--metrics: no address");
    const char *colon = strrchr (addr, ':');
    if (!colon)
        return err_fail (err, err_len, "--metrics: '%s' is not HOST:PORT or :PORT", addr);
    char *end = NULL;
    long port = strtol (colon + 1, &end, 10);
    if (!end || *end || port <= 0 || port > 65535)
        return err_fail (err, err_len, "--metrics: '%s': the port must be 1..65535", addr);
    char host[256];
    size_t hl = (size_t) (colon - addr);
    if (hl >= sizeof host)
        return err_fail (err, err_len, "--metrics: '%s': host too long", addr);
    memcpy (host, addr, hl);
    host[hl] = '\0';
    struct sockaddr_in sin;
    memset (&sin, 0, sizeof sin);
    sin.sin_family = AF_INET;
    sin.sin_port = htons ((uint16_t) port);
    if (hl == 0 || strcmp (host, "*") == 0 || strcmp (host, "0.0.0.0") == 0)
        sin.sin_addr.s_addr = htonl (INADDR_ANY);
    else {
        struct addrinfo hints = {0}, *res = NULL;
        hints.ai_family = AF_INET;
        int g = getaddrinfo (host, NULL, &hints, &res);
        if (g != 0 || !res)
            return err_fail (err, err_len, "--metrics: cannot resolve '%s': %s", host,
                             gai_strerror (g));
        sin.sin_addr = ((struct sockaddr_in *) (void *) res->ai_addr)->sin_addr;
        freeaddrinfo (res);
    }
    self->httpd = MHD_start_daemon (MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG,
                                    (uint16_t) port, NULL, NULL, s_answer, self,
                                    MHD_OPTION_SOCK_ADDR, &sin,
                                    MHD_OPTION_CONNECTION_TIMEOUT, (unsigned) 10,
                                    MHD_OPTION_CONNECTION_LIMIT, (unsigned) 32, MHD_OPTION_END);
    if (!self->httpd)
        return err_fail (err, err_len, "--metrics: cannot listen on %s: %s", addr,
                         errno ? strerror (errno) : "libmicrohttpd refused");
    return 0;
}

prom_t *prom_start (const prom_family_t *families, size_t n, const char *addr, char *err,
                    size_t err_len)
{
    prom_t *self = prom_new ();
    if (!self) {
        err_set (err, err_len, "--metrics: out of memory");
        return NULL;
    }
    for (size_t i = 0; i < n; i++)
        if (prom_declare (self, families[i].name, families[i].type, families[i].help) != 0) {
            err_set (err, err_len, "--metrics: cannot declare %s", families[i].name);
            prom_destroy (&self);
            return NULL;
        }
    if (prom_serve (self, addr, err, err_len) != 0)
        prom_destroy (&self);
    else
        log_info ("metrics served", "addr=%s path=/metrics", addr);
    return self;
}
