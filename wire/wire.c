/*
 * wire.c - envelope packing and checking, and the study blob (see wire.h).
 *
 * The study blob is a serialized resil.Study. Packing points the protobuf
 * arrays straight at the area's and events' arrays wherever the C types
 * agree, so a city area is not copied twice; only the narrower C types
 * (uint8 kinds, overhead flags) are widened into temporary arrays.
 */
#include "wire.h"
#include "dist.h"
#include "errmsg.h"
#include "params.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- Envelopes ------------------------------------------------------ */

zframe_t *wire_pack (const Resil__Envelope *env)
{
    /* A shallow copy lets us stamp the version without writing to the
     * caller's message; packing only reads the copy. */
    Resil__Envelope copy = *env;
    copy.version = RESIL_PROTOCOL_VERSION;
    size_t size = resil__envelope__get_packed_size (&copy);
    zframe_t *frame = zframe_new (NULL, size);
    if (!frame)
        return NULL;
    if (size > 0)
        resil__envelope__pack (&copy, zframe_data (frame));
    return frame;
}

Resil__Envelope *wire_unpack (zframe_t *frame, char *err, size_t err_len)
{
    if (!frame) {
        err_set (err, err_len, "missing frame");
        return NULL;
    }
    size_t size = zframe_size (frame);
    Resil__Envelope *env =
        resil__envelope__unpack (NULL, size, zframe_data (frame));
    if (!env) {
        err_set (err, err_len,
                 "not a resil Envelope: protobuf decode failed (%zu bytes)", size);
        return NULL;
    }
    if (env->version == 0) {
        err_set (err, err_len,
                 "protocol version missing (this build speaks %d)",
                 RESIL_PROTOCOL_VERSION);
        resil__envelope__free_unpacked (env, NULL);
        return NULL;
    }
    if (env->version != RESIL_PROTOCOL_VERSION) {
        err_set (err, err_len,
                 "protocol version %u not supported (this build speaks %d)",
                 env->version, RESIL_PROTOCOL_VERSION);
        resil__envelope__free_unpacked (env, NULL);
        return NULL;
    }
    if (env->body_case == RESIL__ENVELOPE__BODY__NOT_SET) {
        err_set (err, err_len, "envelope has an empty body");
        resil__envelope__free_unpacked (env, NULL);
        return NULL;
    }
    return env;
}

void wire_free (Resil__Envelope *env)
{
    if (env)
        resil__envelope__free_unpacked (env, NULL);
}

const char *wire_body_name (const Resil__Envelope *env)
{
    if (!env)
        return "none";
    switch (env->body_case) {
    case RESIL__ENVELOPE__BODY_HELLO: return "hello";
    case RESIL__ENVELOPE__BODY_WELCOME: return "welcome";
    case RESIL__ENVELOPE__BODY_BLOB_REQUEST: return "blob_request";
    case RESIL__ENVELOPE__BODY_BLOB_CHUNK: return "blob_chunk";
    case RESIL__ENVELOPE__BODY_WORK: return "work";
    case RESIL__ENVELOPE__BODY_CREDIT: return "credit";
    case RESIL__ENVELOPE__BODY_RESULT: return "result";
    case RESIL__ENVELOPE__BODY_ACK: return "ack";
    case RESIL__ENVELOPE__BODY_FINALIZE: return "finalize";
    case RESIL__ENVELOPE__BODY_FINALIZED: return "finalized";
    case RESIL__ENVELOPE__BODY_HEARTBEAT: return "heartbeat";
    case RESIL__ENVELOPE__BODY_ERROR: return "error";
    case RESIL__ENVELOPE__BODY_BYE: return "bye";
    case RESIL__ENVELOPE__BODY_STATUS_REQUEST: return "status_request";
    case RESIL__ENVELOPE__BODY_STATUS_REPLY: return "status_reply";
    case RESIL__ENVELOPE__BODY_SUBMIT: return "submit";
    case RESIL__ENVELOPE__BODY_SUBMIT_REPLY: return "submit_reply";
    default: return "none";
    }
}

int wire_send (zsock_t *sock, const Resil__Envelope *env)
{
    zframe_t *frame = wire_pack (env);
    if (!frame)
        return -1;
    if (zframe_send (&frame, sock, 0) != 0) {
        zframe_destroy (&frame);
        return -1;
    }
    return 0;
}

int wire_send_to (zsock_t *router, zframe_t *to, const Resil__Envelope *env)
{
    zframe_t *frame = wire_pack (env);
    if (!frame)
        return -1;
    zframe_t *id = zframe_dup (to);
    if (!id || zframe_send (&id, router, ZFRAME_MORE) != 0) {
        zframe_destroy (&id);
        zframe_destroy (&frame);
        return -1;
    }
    if (zframe_send (&frame, router, 0) != 0) {
        zframe_destroy (&frame);
        return -1;
    }
    return 0;
}

/* ---- Hashes --------------------------------------------------------- */

int wire_sha256 (const uint8_t *data, size_t len, uint8_t hash[32])
{
    EVP_MD_CTX *ctx = EVP_MD_CTX_new ();
    if (!ctx)
        return -1;
    unsigned int out_len = 0;
    int ok = EVP_DigestInit_ex (ctx, EVP_sha256 (), NULL) == 1
             && EVP_DigestUpdate (ctx, data, len) == 1
             && EVP_DigestFinal_ex (ctx, hash, &out_len) == 1 && out_len == 32;
    EVP_MD_CTX_free (ctx);
    return ok ? 0 : -1;
}

void wire_thread_stop (void)
{
    OPENSSL_thread_stop ();
}

void wire_hex (const uint8_t *hash, size_t n, char *out)
{
    static const char digits[] = "0123456789abcdef";
    for (size_t i = 0; i < n; i++) {
        out[2 * i] = digits[hash[i] >> 4];
        out[2 * i + 1] = digits[hash[i] & 15];
    }
    out[2 * n] = '\0';
}

void wire_peer_name (char *buf, size_t len)
{
    char host[64] = "localhost";
    gethostname (host, sizeof host - 1);
    host[sizeof host - 1] = '\0';
    snprintf (buf, len, "%s:%d", host, (int) getpid ());
}

/* ---- Study blob: packing -------------------------------------------- */

/* Temporary arrays owned by one wire_study_pack call. */
typedef struct {
    uint32_t *edge_kind;
    protobuf_c_boolean *edge_overhead;
    Resil__Event *events;
    Resil__Event **event_ptrs;
    Resil__Config *configs;
    Resil__Config **config_ptrs;
    Resil__KindFragility *kinds;
    Resil__KindFragility **kind_ptrs;
    Resil__ParamDist *dists;        /* PARAM_COUNT per configuration */
    Resil__ParamDist **dist_ptrs;
    char **event_names;
} pack_tmp_t;

static void s_pack_tmp_free (pack_tmp_t *t)
{
    free (t->edge_kind);
    free (t->edge_overhead);
    free (t->events);
    free (t->event_ptrs);
    free (t->configs);
    free (t->config_ptrs);
    free (t->kinds);
    free (t->kind_ptrs);
    free (t->dists);
    free (t->dist_ptrs);
    free (t->event_names);
}

/* protobuf-c's message structs have non-const pointers although packing only
 * reads through them; this one cast keeps that fact in a single place. */
#define RO(p) ((void *) (uintptr_t) (p))

static int s_pack_nomem (char *err, size_t err_len)
{
    return err_fail (err, err_len, "out of memory packing the study blob");
}

/* The sewer layer, which travels only when the area has one; its presence
 * on the wire is the offsets array, which has n_conduits + 1 entries even
 * for a layer without conduits. */
static int s_pack_sewer (const area_t *a, Resil__Area *area, char *err, size_t err_len)
{
    if (!a->sewer_x)
        return 0;
    if (!a->sewer_y || !a->conduit_from || !a->conduit_to || !a->conduit_length
        || !a->conduit_vert || !a->vert_x || !a->vert_y || !a->pump_node
        || !a->pump_power_node)
        return err_fail (err, err_len, "area sewer layer: missing array");
    area->n_sewer_x = area->n_sewer_y = a->n_sewer_nodes;
    area->sewer_x = RO (a->sewer_x);
    area->sewer_y = RO (a->sewer_y);
    area->n_conduit_from = area->n_conduit_to = area->n_conduit_length = a->n_conduits;
    area->conduit_from = RO (a->conduit_from);
    area->conduit_to = RO (a->conduit_to);
    area->conduit_length = RO (a->conduit_length);
    area->n_conduit_vert = (size_t) a->n_conduits + 1;
    area->conduit_vert = RO (a->conduit_vert);
    area->n_vert_x = area->n_vert_y = a->n_vertices;
    area->vert_x = RO (a->vert_x);
    area->vert_y = RO (a->vert_y);
    area->n_pump_node = area->n_pump_power_node = a->n_pumps;
    area->pump_node = RO (a->pump_node);
    area->pump_power_node = RO (a->pump_power_node);
    return 0;
}

/* The area's message: its arrays borrowed where the C types agree, the
 * uint8 kinds and overhead flags widened into t's arrays. */
static int s_pack_area (const area_t *a, Resil__Area *area, pack_tmp_t *t,
                        char *err, size_t err_len)
{
    area->name = RO (a->name);
    area->srid = a->srid;
    area->n_node_x = area->n_node_y = a->n_nodes;
    area->node_x = RO (a->node_x);
    area->node_y = RO (a->node_y);
    area->n_edge_from = area->n_edge_to = area->n_edge_kind = area->n_edge_overhead =
        area->n_edge_veg = area->n_edge_length = area->n_edge_patch =
            area->n_edge_feeder = a->n_edges;
    area->edge_from = RO (a->edge_from);
    area->edge_to = RO (a->edge_to);
    area->edge_veg = RO (a->edge_veg);
    area->edge_length = RO (a->edge_length);
    area->edge_patch = RO (a->edge_patch);
    area->edge_feeder = RO (a->edge_feeder);
    if (a->n_edges > 0) {
        t->edge_kind = malloc (a->n_edges * sizeof *t->edge_kind);
        t->edge_overhead = malloc (a->n_edges * sizeof *t->edge_overhead);
        if (!t->edge_kind || !t->edge_overhead)
            return s_pack_nomem (err, err_len);
        for (uint32_t i = 0; i < a->n_edges; i++) {
            t->edge_kind[i] = a->edge_kind[i];
            if (a->edge_overhead[i] > 1)
                return err_fail (err, err_len,
                                 "area.edge_overhead[%u]: must be 0 or 1, got %u", i,
                                 (unsigned) a->edge_overhead[i]);
            t->edge_overhead[i] = a->edge_overhead[i];
        }
    }
    area->edge_kind = t->edge_kind;
    area->edge_overhead = t->edge_overhead;
    area->n_feeder_root = a->n_feeders;
    area->feeder_root = RO (a->feeder_root);
    area->n_cust_x = area->n_cust_y = area->n_cust_count = area->n_cust_node =
        a->n_customers;
    area->cust_x = RO (a->cust_x);
    area->cust_y = RO (a->cust_y);
    area->cust_count = RO (a->cust_count);
    area->cust_node = RO (a->cust_node);
    area->n_patch_box = (size_t) a->n_patches * 4;
    area->patch_box = RO (a->patch_box);
    area->n_depot_x = area->n_depot_y = a->n_depots;
    area->depot_x = RO (a->depot_x);
    area->depot_y = RO (a->depot_y);
    return s_pack_sewer (a, area, err, err_len);
}

/* The events' messages, gusts and observations borrowed. */
static int s_pack_events (const event_t *ev, uint32_t n_ev, Resil__Study *st, pack_tmp_t *t,
                          char *err, size_t err_len)
{
    if (n_ev > 0) {
        t->events = calloc (n_ev, sizeof *t->events);
        t->event_ptrs = calloc (n_ev, sizeof *t->event_ptrs);
        if (!t->events || !t->event_ptrs)
            return s_pack_nomem (err, err_len);
    }
    for (uint32_t i = 0; i < n_ev; i++) {
        Resil__Event *e = &t->events[i];
        resil__event__init (e);
        e->name = RO (ev[i].name);
        e->start_unix = ev[i].start_unix;
        e->n_hours = ev[i].n_hours;
        e->n_patches = ev[i].n_patches;
        e->n_gust = (size_t) ev[i].n_hours * ev[i].n_patches;
        e->gust = RO (ev[i].gust);
        if (e->n_gust > 0 && !e->gust)
            return err_fail (err, err_len, "events[%u].gust: missing array", i);
        e->n_observed = ev[i].n_observed;
        e->observed = RO (ev[i].observed);
        if (e->n_observed > 0 && !e->observed)
            return err_fail (err, err_len, "events[%u].observed: missing array", i);
        t->event_ptrs[i] = e;
    }
    st->n_events = n_ev;
    st->events = t->event_ptrs;
    return 0;
}

/* The configuration's distributions into m, in param_t order; dists and
 * dist_ptrs have room for PARAM_COUNT. A configuration without any packs
 * to the bytes it packed to before distributions existed. */
static void s_pack_dists (const config_t *c, Resil__Config *m, Resil__ParamDist *dists,
                          Resil__ParamDist **dist_ptrs)
{
    size_t n = 0;
    for (int p = 0; p < PARAM_COUNT; p++) {
        const dist_t *d = &c->dist[p];
        if (d->kind == DIST_NONE)
            continue;
        resil__param_dist__init (&dists[n]);
        dists[n].field = wire_str (param_name (p));
        dists[n].kind = (uint32_t) d->kind;
        dists[n].n_p = (size_t) dist_n_params ((int) d->kind);
        dists[n].p = RO (d->p);
        dist_ptrs[n] = &dists[n];
        n++;
    }
    m->n_dists = n;
    m->dists = n ? dist_ptrs : NULL;
}

/* One configuration's message; kinds holds its KIND_COUNT fragilities. */
static void s_pack_config (const config_t *c, Resil__Config *m, Resil__KindFragility *kinds,
                           Resil__KindFragility **kind_ptrs)
{
    resil__config__init (m);
    m->name = RO (c->name);
    m->fragility_factor = c->fragility_factor;
    for (int k = 0; k < KIND_COUNT; k++) {
        resil__kind_fragility__init (&kinds[k]);
        kinds[k].theta = c->kind[k].theta;
        kinds[k].beta = c->kind[k].beta;
        kind_ptrs[k] = &kinds[k];
    }
    m->n_kind = KIND_COUNT;
    m->kind = kind_ptrs;
    m->k_v = c->k_v;
    m->l_ref = c->l_ref;
    m->services_overhead = c->services_overhead;
    m->crews = c->crews;
    m->repair_min_h = c->repair_min_h;
    m->repair_max_h = c->repair_max_h;
    m->speed_kmh = c->speed_kmh;
    m->policy = (uint32_t) c->policy;
    m->w_c = c->w_c;
    m->w_b = c->w_b;
    m->w_d = c->w_d;
    m->backlog_ramp_h = c->backlog_ramp_h;
    m->repair_start = (uint32_t) c->repair_start;
    m->safety_gust = c->safety_gust;
    m->flood = c->flood;
    m->flood_delay_h = c->flood_delay_h;
    m->front_min_m = c->front_min_m;
    m->front_extra_m = c->front_extra_m;
    m->grow_min_m = c->grow_min_m;
    m->grow_max_m = c->grow_max_m;
    m->r_max_m = c->r_max_m;
    m->shrink_min_m = c->shrink_min_m;
    m->shrink_max_m = c->shrink_max_m;
}

/* The study's own fields, its event names and its configurations. */
static int s_pack_study (const study_t *s, Resil__Study *st, pack_tmp_t *t,
                         char *err, size_t err_len)
{
    st->name = RO (s->name);
    st->id = RO (s->id);
    st->seed = s->seed;
    st->episodes = s->episodes;
    st->unit_episodes = s->unit_episodes;
    st->area_generator = RO (s->area_source.generator);
    st->area_preset = RO (s->area_source.preset);
    st->area_seed = s->area_source.seed;
    st->ladder_tolerance = s->ladder_tolerance;
    if (s->n_event_names > 0) {
        t->event_names = malloc (s->n_event_names * sizeof *t->event_names);
        if (!t->event_names)
            return s_pack_nomem (err, err_len);
        for (uint32_t i = 0; i < s->n_event_names; i++)
            t->event_names[i] = RO (s->event_names[i]);
    }
    st->n_event_names = s->n_event_names;
    st->event_names = t->event_names;
    if (s->n_configs > 0) {
        size_t nk = (size_t) s->n_configs * KIND_COUNT;
        t->configs = calloc (s->n_configs, sizeof *t->configs);
        t->config_ptrs = calloc (s->n_configs, sizeof *t->config_ptrs);
        t->kinds = calloc (nk, sizeof *t->kinds);
        t->kind_ptrs = calloc (nk, sizeof *t->kind_ptrs);
        size_t nd = (size_t) s->n_configs * PARAM_COUNT;
        t->dists = calloc (nd, sizeof *t->dists);
        t->dist_ptrs = calloc (nd, sizeof *t->dist_ptrs);
        if (!t->configs || !t->config_ptrs || !t->kinds || !t->kind_ptrs || !t->dists
            || !t->dist_ptrs)
            return s_pack_nomem (err, err_len);
    }
    for (uint32_t i = 0; i < s->n_configs; i++) {
        s_pack_config (&s->configs[i], &t->configs[i], &t->kinds[(size_t) i * KIND_COUNT],
                       &t->kind_ptrs[(size_t) i * KIND_COUNT]);
        s_pack_dists (&s->configs[i], &t->configs[i], &t->dists[(size_t) i * PARAM_COUNT],
                      &t->dist_ptrs[(size_t) i * PARAM_COUNT]);
        t->config_ptrs[i] = &t->configs[i];
    }
    st->n_configs = s->n_configs;
    st->configs = t->config_ptrs;
    return 0;
}

int wire_study_pack (const study_t *s, const area_t *a, const event_t *ev,
                     uint32_t n_ev, uint8_t **blob, size_t *len,
                     uint8_t hash[32], char *err, size_t err_len)
{
    if (!s || !a || (n_ev > 0 && !ev) || !blob || !len || !hash)
        return err_fail (err, err_len, "wire_study_pack: missing argument");
    *blob = NULL;
    *len = 0;
    pack_tmp_t t = {0};
    Resil__Area area = RESIL__AREA__INIT;
    Resil__Study st = RESIL__STUDY__INIT;
    st.area = &area;
    uint8_t *out = NULL;
    size_t size = 0;
    int rc = -1;
    if (s_pack_area (a, &area, &t, err, err_len) != 0
        || s_pack_study (s, &st, &t, err, err_len) != 0
        || s_pack_events (ev, n_ev, &st, &t, err, err_len) != 0)
        goto done;
    size = resil__study__get_packed_size (&st);
    out = malloc (size > 0 ? size : 1);
    if (!out) {
        s_pack_nomem (err, err_len);
        goto done;
    }
    resil__study__pack (&st, out);
    if (wire_sha256 (out, size, hash) != 0) {
        free (out);
        err_set (err, err_len, "SHA-256 of the study blob failed");
        goto done;
    }
    *blob = out;
    *len = size;
    rc = 0;
done:
    s_pack_tmp_free (&t);
    return rc;
}

/* ---- Study blob: unpacking ------------------------------------------ */

/* Copies a decoded string into a fixed buffer, refusing one that would not
 * fit so that a round trip never silently truncates. */
static int s_copy_str (char *dst, size_t cap, const char *src, const char *what,
                     char *err, size_t err_len)
{
    size_t n = src ? strlen (src) : 0;
    if (n >= cap)
        return err_fail (err, err_len, "%s: %zu characters, at most %zu fit", what, n,
                         cap - 1);
    memcpy (dst, src ? src : "", n);
    dst[n] = '\0';
    return 0;
}

/* The sewer layer of a decoded Area: absent when the offsets array is
 * empty (and then every other sewer array must be empty too), otherwise
 * parallel arrays whose lengths must agree with one another. Values are
 * checked afterwards by area_validate. */
static int s_unpack_sewer (const Resil__Area *m, area_t *a, char *err, size_t err_len)
{
    if (m->n_conduit_vert == 0) {
        if (m->n_sewer_x || m->n_sewer_y || m->n_conduit_from || m->n_conduit_to
            || m->n_conduit_length || m->n_vert_x || m->n_vert_y || m->n_pump_node
            || m->n_pump_power_node) {
            return err_fail (err, err_len,
                             "study blob: area sewer arrays present without conduit offsets");
        }
        return 0;
    }
    size_t ns = m->n_sewer_x, nc = m->n_conduit_vert - 1, nv = m->n_vert_x,
           np = m->n_pump_node;
    if (m->n_sewer_y != ns)
        return err_fail (err, err_len, "study blob: area sewer node arrays differ in length");
    if (m->n_conduit_from != nc || m->n_conduit_to != nc || m->n_conduit_length != nc)
        return err_fail (err, err_len,
                         "study blob: area conduit arrays differ in length (%zu offsets for "
                         "%zu/%zu/%zu conduits)", m->n_conduit_vert, m->n_conduit_from,
                         m->n_conduit_to, m->n_conduit_length);
    if (m->n_vert_y != nv)
        return err_fail (err, err_len, "study blob: area conduit vertex arrays differ in length");
    if (m->n_pump_power_node != np)
        return err_fail (err, err_len, "study blob: area pump arrays differ in length");
    if (ns > UINT32_MAX || nc >= UINT32_MAX || nv > UINT32_MAX || np > UINT32_MAX)
        return err_fail (err, err_len, "study blob: area sewer layer too large");
    if (area_add_sewer (a, (uint32_t) ns, (uint32_t) nc, (uint32_t) nv, (uint32_t) np) != 0)
        return err_fail (err, err_len, "out of memory unpacking the sewer layer");
    if (ns) {
        memcpy (a->sewer_x, m->sewer_x, ns * sizeof (double));
        memcpy (a->sewer_y, m->sewer_y, ns * sizeof (double));
    }
    if (nc) {
        memcpy (a->conduit_from, m->conduit_from, nc * sizeof (uint32_t));
        memcpy (a->conduit_to, m->conduit_to, nc * sizeof (uint32_t));
        memcpy (a->conduit_length, m->conduit_length, nc * sizeof (double));
    }
    memcpy (a->conduit_vert, m->conduit_vert, (nc + 1) * sizeof (uint32_t));
    if (nv) {
        memcpy (a->vert_x, m->vert_x, nv * sizeof (double));
        memcpy (a->vert_y, m->vert_y, nv * sizeof (double));
    }
    if (np) {
        memcpy (a->pump_node, m->pump_node, np * sizeof (uint32_t));
        memcpy (a->pump_power_node, m->pump_power_node, np * sizeof (uint32_t));
    }
    return 0;
}

/* The power-network arrays of a decoded Area must agree in length, fit
 * the C counts and name known kinds. */
static int s_check_area_arrays (const Resil__Area *m, char *err, size_t err_len)
{
    size_t nn = m->n_node_x, ne = m->n_edge_from, nc = m->n_cust_x;
    if (m->n_node_y != nn)
        return err_fail (err, err_len, "study blob: area node arrays differ in length");
    if (m->n_edge_to != ne || m->n_edge_kind != ne || m->n_edge_overhead != ne
        || m->n_edge_veg != ne || m->n_edge_length != ne
        || m->n_edge_patch != ne || m->n_edge_feeder != ne)
        return err_fail (err, err_len, "study blob: area edge arrays differ in length");
    if (m->n_cust_y != nc || m->n_cust_count != nc || m->n_cust_node != nc)
        return err_fail (err, err_len, "study blob: area customer arrays differ in length");
    if (m->n_patch_box % 4 != 0)
        return err_fail (err, err_len, "study blob: area patch boxes not a multiple of 4 values");
    if (m->n_depot_y != m->n_depot_x)
        return err_fail (err, err_len, "study blob: area depot arrays differ in length");
    if (nn > UINT32_MAX || ne > UINT32_MAX || nc > UINT32_MAX)
        return err_fail (err, err_len, "study blob: area too large");
    for (size_t i = 0; i < ne; i++)
        if (m->edge_kind[i] >= KIND_COUNT)
            return err_fail (err, err_len, "study blob: area.edge_kind[%zu] = %u is not a kind",
                             i, m->edge_kind[i]);
    return 0;
}

/* Copies the power-network arrays of a checked Area into a. */
static void s_copy_area_arrays (const Resil__Area *m, area_t *a)
{
    size_t nn = m->n_node_x, ne = m->n_edge_from, nc = m->n_cust_x;
    a->srid = m->srid;
    if (nn) {
        memcpy (a->node_x, m->node_x, nn * sizeof (double));
        memcpy (a->node_y, m->node_y, nn * sizeof (double));
    }
    if (ne) {
        memcpy (a->edge_from, m->edge_from, ne * sizeof (uint32_t));
        memcpy (a->edge_to, m->edge_to, ne * sizeof (uint32_t));
        memcpy (a->edge_veg, m->edge_veg, ne * sizeof (float));
        memcpy (a->edge_length, m->edge_length, ne * sizeof (double));
        memcpy (a->edge_patch, m->edge_patch, ne * sizeof (uint32_t));
        memcpy (a->edge_feeder, m->edge_feeder, ne * sizeof (uint32_t));
        for (size_t i = 0; i < ne; i++) {
            a->edge_kind[i] = (uint8_t) m->edge_kind[i];
            a->edge_overhead[i] = m->edge_overhead[i] ? 1 : 0;
        }
    }
    if (m->n_feeder_root)
        memcpy (a->feeder_root, m->feeder_root, m->n_feeder_root * sizeof (uint32_t));
    if (nc) {
        memcpy (a->cust_x, m->cust_x, nc * sizeof (double));
        memcpy (a->cust_y, m->cust_y, nc * sizeof (double));
        memcpy (a->cust_count, m->cust_count, nc * sizeof (uint32_t));
        memcpy (a->cust_node, m->cust_node, nc * sizeof (uint32_t));
    }
    if (m->n_patch_box)
        memcpy (a->patch_box, m->patch_box, m->n_patch_box * sizeof (double));
    if (m->n_depot_x) {
        memcpy (a->depot_x, m->depot_x, m->n_depot_x * sizeof (double));
        memcpy (a->depot_y, m->depot_y, m->n_depot_x * sizeof (double));
    }
}

static area_t *s_unpack_area (const Resil__Area *m, char *err, size_t err_len)
{
    if (!m) {
        err_set (err, err_len, "study blob: area missing");
        return NULL;
    }
    if (s_check_area_arrays (m, err, err_len) != 0)
        return NULL;
    area_t *a = area_new ((uint32_t) m->n_node_x, (uint32_t) m->n_edge_from,
                          (uint32_t) m->n_feeder_root, (uint32_t) m->n_cust_x,
                          (uint32_t) (m->n_patch_box / 4), (uint32_t) m->n_depot_x);
    if (!a) {
        err_set (err, err_len, "out of memory unpacking the study area");
        return NULL;
    }
    if (s_copy_str (a->name, sizeof a->name, m->name, "area.name", err, err_len) != 0)
        goto fail;
    s_copy_area_arrays (m, a);
    if (s_unpack_sewer (m, a, err, err_len) != 0)
        goto fail;
    /* The engine indexes these arrays without bounds checks, so whatever a
     * blob says is checked here once: a corrupt or hostile blob (offsets not
     * monotone, an index out of range) is refused with area_validate's
     * reason instead of being read out of bounds later. */
    char why[256];
    if (area_validate (a, why, sizeof why) != 0) {
        err_set (err, err_len, "study blob: %s", why);
        goto fail;
    }
    return a;
fail:
    area_destroy (&a);
    return NULL;
}

/* A decoded configuration's distributions: each on a field that may have
 * one, at most once, of a known kind with its parameters, valid. */
static int s_unpack_dists (const Resil__Config *m, config_t *c, uint32_t i, char *err,
                           size_t err_len)
{
    memset (c->dist, 0, sizeof c->dist);
    for (size_t k = 0; k < m->n_dists; k++) {
        const Resil__ParamDist *d = m->dists[k];
        int p = param_from_name (d->field);
        if (p < 0)
            return err_fail (err, err_len,
                             "study blob: configs[%u].dists[%zu]: \"%.64s\" is not a field a "
                             "distribution may be on", i, k, d->field ? d->field : "");
        if (c->dist[p].kind != DIST_NONE)
            return err_fail (err, err_len, "study blob: configs[%u]: two distributions on %s",
                             i, param_name (p));
        if (d->kind == DIST_NONE || d->kind >= DIST_COUNT
            || d->n_p != (size_t) dist_n_params ((int) d->kind))
            return err_fail (err, err_len,
                             "study blob: configs[%u].%s: distribution kind %u with %zu "
                             "parameters", i, param_name (p), d->kind, d->n_p);
        dist_t x = {.kind = (dist_kind_t) d->kind};
        if (d->n_p > 0) /* never NULL then: checked above */
            memcpy (x.p, d->p, d->n_p * sizeof (double));
        char why[256];
        if (dist_check (&x, why, sizeof why) != 0)
            return err_fail (err, err_len, "study blob: configs[%u].%s: %s", i, param_name (p),
                             why);
        c->dist[p] = x;
    }
    return 0;
}

static int s_unpack_config (const Resil__Config *m, config_t *c, uint32_t i,
                          char *err, size_t err_len)
{
    char what[48];
    snprintf (what, sizeof what, "configs[%u].name", i);
    if (s_copy_str (c->name, sizeof c->name, m->name, what, err, err_len) != 0)
        return -1;
    if (m->n_kind != KIND_COUNT)
        return err_fail (err, err_len,
                         "study blob: configs[%u] has %zu kind fragilities, expected %d",
                         i, m->n_kind, KIND_COUNT);
    if (m->policy >= POLICY_COUNT)
        return err_fail (err, err_len, "study blob: configs[%u].policy = %u is not a policy",
                         i, m->policy);
    if (m->repair_start > REPAIR_DURING)
        return err_fail (err, err_len,
                         "study blob: configs[%u].repair_start = %u is not a rule", i,
                         m->repair_start);
    c->fragility_factor = m->fragility_factor;
    for (int k = 0; k < KIND_COUNT; k++) {
        c->kind[k].theta = m->kind[k]->theta;
        c->kind[k].beta = m->kind[k]->beta;
    }
    c->k_v = m->k_v;
    c->l_ref = m->l_ref;
    c->services_overhead = m->services_overhead != 0;
    c->crews = m->crews;
    c->repair_min_h = m->repair_min_h;
    c->repair_max_h = m->repair_max_h;
    c->speed_kmh = m->speed_kmh;
    c->policy = (policy_t) m->policy;
    c->w_c = m->w_c;
    c->w_b = m->w_b;
    c->w_d = m->w_d;
    c->backlog_ramp_h = m->backlog_ramp_h;
    c->repair_start = (repair_start_t) m->repair_start;
    c->safety_gust = m->safety_gust;
    c->flood = m->flood != 0;
    c->flood_delay_h = m->flood_delay_h;
    c->front_min_m = m->front_min_m;
    c->front_extra_m = m->front_extra_m;
    c->grow_min_m = m->grow_min_m;
    c->grow_max_m = m->grow_max_m;
    c->r_max_m = m->r_max_m;
    c->shrink_min_m = m->shrink_min_m;
    c->shrink_max_m = m->shrink_max_m;
    return s_unpack_dists (m, c, i, err, err_len);
}

static void s_free_events (event_t *ev, uint32_t n)
{
    if (!ev)
        return;
    for (uint32_t i = 0; i < n; i++)
        event_free (&ev[i]);
    free (ev);
}

static int s_unpack_nomem (char *err, size_t err_len)
{
    return err_fail (err, err_len, "out of memory unpacking the study blob");
}

/* The study's own fields, event names and configurations into st (whose
 * arrays the caller frees, also on failure). */
static int s_unpack_study (const Resil__Study *m, study_t *st, char *err, size_t err_len)
{
    if (s_copy_str (st->name, sizeof st->name, m->name, "study.name", err, err_len)
        || s_copy_str (st->id, sizeof st->id, m->id, "study.id", err, err_len)
        || s_copy_str (st->area_source.generator, sizeof st->area_source.generator,
                       m->area_generator, "study.area_generator", err, err_len)
        || s_copy_str (st->area_source.preset, sizeof st->area_source.preset,
                       m->area_preset, "study.area_preset", err, err_len))
        return -1;
    st->seed = m->seed;
    st->episodes = m->episodes;
    st->unit_episodes = m->unit_episodes;
    st->area_source.seed = m->area_seed;
    st->ladder_tolerance = m->ladder_tolerance;
    if (m->n_event_names > 0) {
        st->event_names = calloc (m->n_event_names, sizeof *st->event_names);
        if (!st->event_names)
            return s_unpack_nomem (err, err_len);
        st->n_event_names = (uint32_t) m->n_event_names;
        for (size_t i = 0; i < m->n_event_names; i++) {
            char what[48];
            snprintf (what, sizeof what, "study.event_names[%zu]", i);
            if (s_copy_str (st->event_names[i], sizeof st->event_names[i],
                            m->event_names[i], what, err, err_len) != 0)
                return -1;
        }
    }
    if (m->n_configs > 0) {
        st->configs = calloc (m->n_configs, sizeof *st->configs);
        if (!st->configs)
            return s_unpack_nomem (err, err_len);
        st->n_configs = (uint32_t) m->n_configs;
        for (size_t i = 0; i < m->n_configs; i++)
            if (s_unpack_config (m->configs[i], &st->configs[i], (uint32_t) i,
                                 err, err_len) != 0)
                return -1;
    }
    return 0;
}

/* Decoded event i into ev (allocated here; the caller frees it). */
static int s_unpack_event (const Resil__Event *e, size_t i, event_t *ev,
                           char *err, size_t err_len)
{
    if ((uint64_t) e->n_hours * e->n_patches != e->n_gust)
        return err_fail (err, err_len,
                         "study blob: events[%zu] has %zu gusts, expected %u hours x %u patches",
                         i, e->n_gust, e->n_hours, e->n_patches);
    if (e->n_observed > UINT32_MAX)
        return err_fail (err, err_len, "study blob: events[%zu] observed too long", i);
    if (event_alloc (ev, e->n_hours, e->n_patches, (uint32_t) e->n_observed) != 0)
        return s_unpack_nomem (err, err_len);
    char what[48];
    snprintf (what, sizeof what, "events[%zu].name", i);
    if (s_copy_str (ev->name, sizeof ev->name, e->name, what, err, err_len) != 0)
        return -1;
    ev->start_unix = e->start_unix;
    ev->n_hours = e->n_hours;
    ev->n_patches = e->n_patches;
    ev->n_observed = (uint32_t) e->n_observed;
    if (e->n_gust)
        memcpy (ev->gust, e->gust, e->n_gust * sizeof (float));
    if (e->n_observed)
        memcpy (ev->observed, e->observed, e->n_observed * sizeof (uint32_t));
    return 0;
}

int wire_study_unpack (const uint8_t *blob, size_t len, study_t *s,
                       area_t **a, event_t **ev, uint32_t *n_ev,
                       char *err, size_t err_len)
{
    if (!blob || !s || !a || !ev || !n_ev)
        return err_fail (err, err_len, "wire_study_unpack: missing argument");
    Resil__Study *m = resil__study__unpack (NULL, len, blob);
    if (!m)
        return err_fail (err, err_len, "study blob: protobuf decode failed (%zu bytes)", len);
    area_t *area = NULL;
    event_t *events = NULL;
    uint32_t n_events = 0;
    study_t st;
    memset (&st, 0, sizeof st);
    if (s_unpack_study (m, &st, err, err_len) != 0
        || !(area = s_unpack_area (m->area, err, err_len)))
        goto fail;
    if (m->n_events > 0 && !(events = calloc (m->n_events, sizeof *events))) {
        s_unpack_nomem (err, err_len);
        goto fail;
    }
    /* events[0..n_events-1] are the ones to free on failure. */
    for (size_t i = 0; i < m->n_events; i++) {
        n_events = (uint32_t) i + 1;
        if (s_unpack_event (m->events[i], i, &events[i], err, err_len) != 0)
            goto fail;
    }
    resil__study__free_unpacked (m, NULL);
    *s = st;
    *a = area;
    *ev = events;
    *n_ev = n_events;
    return 0;
fail:
    s_free_events (events, n_events);
    area_destroy (&area);
    free (st.event_names);
    free (st.configs);
    resil__study__free_unpacked (m, NULL);
    return -1;
}
