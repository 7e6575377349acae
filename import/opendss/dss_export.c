/*
 * dss_export.c - writes a study area as an OpenDSS model (opendss.h,
 * opendss_export), so that OpenDSS and other tools read the same network
 * and the importer reads it back into the same area.
 *
 * The model states each edge's kind the way the importer's rules read it
 * (docs/import-opendss.md): every feeder root is a 12.47 kV source (the
 * circuit's own for feeder 0, a Vsource for the others); primary and lateral
 * edges are 3- and 1-phase medium-voltage lines; a secondary edge leaving a
 * medium-voltage node is a 12.47/0.24 kV transformer, one leaving a
 * low-voltage node a low-voltage line (or, when it ends at a leaf holding
 * customers, which the importer would read as a service drop, a 0.24/0.24 kV
 * transformer); a primary or lateral edge leaving a low-voltage node is a
 * step-up transformer; service drops are lines in Services.dss. Lines carry
 * their length in metres and linetype=oh/ug; transformers carry overhead or
 * underground as the word "oh" or "ug" in their name. Buses are "n<node>",
 * lines and transformers "e<edge>", loads "c<customer>" with numcust.
 */
#include "opendss.h"
#include "errmsg.h"
#include "fileio.h"

#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MV_KV 12.47
#define LV_KV 0.24

typedef struct {
    const char *dir;
    char *err;
    size_t err_len;
    FILE *f[5]; /* Master, Lines, Services, Transformers, Loads; Buscoords via f[0] path */
} out_t;

static FILE *s_open (out_t *o, const char *name)
{
    char path[4200];
    snprintf (path, sizeof path, "%s/%s", o->dir, name);
    FILE *f = fopen (path, "w");
    if (!f)
        err_set (o->err, o->err_len, "cannot write %s: %s", path, strerror (errno));
    return f;
}

static int s_close (out_t *o, FILE **f, const char *name)
{
    if (!*f)
        return 0;
    int bad = ferror (*f);
    if (fclose (*f) != 0 || bad) {
        *f = NULL;
        return err_fail (o->err, o->err_len, "cannot write %s/%s: %s", o->dir, name,
                         strerror (errno ? errno : EIO));
    }
    *f = NULL;
    return 0;
}

int opendss_export (const area_t *a, const char *dir, char *err, size_t err_len)
{
    char verr[256];
    if (area_validate (a, verr, sizeof verr) != 0)
        return err_fail (err, err_len, "opendss export: %s", verr);
    if (file_mkdirs (dir) != 0)
        return err_fail (err, err_len, "opendss export: cannot make folder %s: %s", dir,
                         strerror (errno));
    uint32_t nn = a->n_nodes, ne = a->n_edges;
    /* Each node's incoming edge, children count, customers; then node
     * voltage classes in an order where every edge's upstream node comes
     * first (breadth-first from the roots). */
    uint32_t *in = malloc ((nn ? nn : 1) * sizeof *in), *nchild = calloc (nn ? nn : 1, sizeof *nchild);
    uint32_t *off = calloc ((size_t) nn + 1, sizeof *off), *kids = malloc ((ne ? ne : 1) * sizeof *kids);
    uint32_t *queue = malloc ((nn ? nn : 1) * sizeof *queue), *ncust = calloc (nn ? nn : 1, sizeof *ncust);
    uint8_t *lv = calloc (nn ? nn : 1, 1);
    out_t o = {.dir = dir, .err = err, .err_len = err_len};
    int rc = -1;
    if (!in || !nchild || !off || !kids || !queue || !ncust || !lv) {
        err_set (err, err_len, "opendss export: out of memory");
        goto done;
    }
    for (uint32_t n = 0; n < nn; n++)
        in[n] = UINT32_MAX;
    for (uint32_t e = 0; e < ne; e++) {
        in[a->edge_to[e]] = e;
        nchild[a->edge_from[e]]++;
    }
    for (uint32_t n = 0; n < nn; n++)
        off[n + 1] = off[n] + nchild[n];
    {
        uint32_t *fill = calloc (nn ? nn : 1, sizeof *fill);
        if (!fill) {
            err_set (err, err_len, "opendss export: out of memory");
            goto done;
        }
        for (uint32_t e = 0; e < ne; e++) {
            uint32_t u = a->edge_from[e];
            kids[off[u] + fill[u]++] = e;
        }
        free (fill);
    }
    for (uint32_t c = 0; c < a->n_customers; c++)
        ncust[a->cust_node[c]]++;

    static const char *names[5] = {"Master.dss", "Lines.dss", "Services.dss",
                                   "Transformers.dss", "Loads.dss"};
    for (int i = 0; i < 5; i++)
        if (!(o.f[i] = s_open (&o, names[i])))
            goto done;
    FILE *master = o.f[0], *lines = o.f[1], *svc = o.f[2], *xf = o.f[3], *loads = o.f[4];
    fprintf (master,
             "! OpenDSS model of the resil study area '%s' (coordinates in EPSG:%d, metres),\n"
             "! written by resil export opendss: %u nodes, %u components, %u feeders,\n"
             "! %u customer points. Import it back with\n"
             "!   resil import opendss --name NAME --srid %d Master.dss\n"
             "Clear\n",
             a->name, (int) a->srid, nn, ne, a->n_feeders, a->n_customers, (int) a->srid);
    for (uint32_t f = 0; f < a->n_feeders; f++) {
        if (f == 0)
            fprintf (master, "New Circuit.%s bus1=n%u basekv=%.2f\n", "area", a->feeder_root[0],
                     MV_KV);
        else
            fprintf (master, "New Vsource.feeder%u bus1=n%u basekv=%.2f\n", f, a->feeder_root[f],
                     MV_KV);
    }
    fprintf (master, "Redirect Lines.dss\nRedirect Services.dss\nRedirect Transformers.dss\n"
                     "Redirect Loads.dss\nBuscoords Buscoords.dss\n");
    uint32_t nq = 0;
    for (uint32_t f = 0; f < a->n_feeders; f++)
        queue[nq++] = a->feeder_root[f];
    for (uint32_t q = 0; q < nq; q++) {
        uint32_t u = queue[q];
        for (uint32_t k = off[u]; k < off[u + 1]; k++) {
            uint32_t e = kids[k], v = a->edge_to[e];
            int kind = a->edge_kind[e];
            const char *oh = a->edge_overhead[e] ? "oh" : "ug";
            queue[nq++] = v;
            if (kind == KIND_SERVICE) {
                lv[v] = lv[u];
                fprintf (svc, "New Line.e%u bus1=n%u bus2=n%u phases=1 length=%.17g units=m "
                              "linetype=%s\n", e, u, v, a->edge_length[e], oh);
                continue;
            }
            bool want_lv = kind == KIND_SECONDARY;
            int phases = kind == KIND_PRIMARY ? 3 : 1;
            /* An LV line into a leaf with customers reads as a service drop:
             * a 0.24/0.24 kV transformer says secondary instead. */
            bool leaf_load = nchild[v] == 0 && ncust[v] > 0;
            if (want_lv == (bool) lv[u] && !(want_lv && leaf_load)) {
                lv[v] = lv[u];
                fprintf (lines, "New Line.e%u bus1=n%u bus2=n%u phases=%d length=%.17g units=m "
                                "linetype=%s\n", e, u, v, phases, a->edge_length[e], oh);
            } else {
                lv[v] = want_lv;
                fprintf (xf, "New Transformer.e%u_%s phases=%d windings=2 buses=[n%u n%u] "
                             "kvs=[%.2f %.2f] kvas=[50 50]\n", e, oh, phases, u, v,
                         lv[u] ? LV_KV : MV_KV, want_lv ? LV_KV : MV_KV);
            }
        }
    }
    for (uint32_t c = 0; c < a->n_customers; c++) {
        uint32_t n = a->cust_node[c];
        fprintf (loads, "New Load.c%u bus1=n%u phases=1 kv=%.2f kw=1 numcust=%u\n", c, n,
                 lv[n] ? LV_KV : MV_KV, a->cust_count[c]);
    }
    for (int i = 0; i < 5; i++)
        if (s_close (&o, &o.f[i], names[i]) != 0)
            goto done;
    {
        FILE *bc = s_open (&o, "Buscoords.dss");
        if (!bc)
            goto done;
        for (uint32_t n = 0; n < nn; n++)
            fprintf (bc, "n%u, %.17g, %.17g\n", n, a->node_x[n], a->node_y[n]);
        if (s_close (&o, &bc, "Buscoords.dss") != 0)
            goto done;
    }
    rc = 0;
done:
    for (int i = 0; i < 5; i++)
        if (o.f[i])
            fclose (o.f[i]);
    free (in);
    free (nchild);
    free (off);
    free (kids);
    free (queue);
    free (ncust);
    free (lv);
    return rc;
}
