/*
 * runner.c - a worker's compute thread (runner.h).
 *
 * Commands are two-frame messages, [name][struct bytes], over the inproc
 * actor pipe; the struct is copied as bytes because both ends are this
 * process. A blob travels as a pointer whose ownership passes with it, so a
 * city blob is not copied through the pipe.
 */
#include "runner.h"

#include "coupled.h"
#include "engine.h"
#include "errmsg.h"
#include "params.h"
#include "wire.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Damage samplers kept (per event x damage parameters). A study's configs
 * usually share a few damage parameter sets, and units arrive event by
 * event, so a handful of slots covers the working set; a set with
 * uncertain damage fields needs up to five, one per covering level
 * (damage.h), so that two such sets of one event and a few plain ones fit.
 * A sampler holds about 37 bytes per exposed component (3 MB on the city
 * area's strongest event). */
#define RUNNER_DAMAGE_CACHE 16

typedef struct {
    uint8_t *blob;
    size_t len;
    uint8_t hash[32];
} study_cmd_t;

typedef struct {
    uint64_t key;
    uint32_t event;
    damage_t *dmg;
    uint64_t used; /* LRU stamp */
} slot_t;

typedef struct {
    zsock_t *pipe;
    const char *name;
    bool have;
    study_t study;
    area_t *area;
    event_t *events;
    uint32_t n_events;
    engine_t *engine;
    coupled_t *coupled;       /* built at the first coupled unit (coupled.h) */
    slot_t cache[RUNNER_DAMAGE_CACHE];
    uint64_t clock;
    episode_result_t res;
    uint32_t *fh_ids;         /* engine_feeder_hours scratch, reused across episodes */
    double *fh_vals;
    size_t fh_cap;
    bool stop;
} runner_t;

static void s_drop_study (runner_t *self)
{
    for (int i = 0; i < RUNNER_DAMAGE_CACHE; i++)
        damage_destroy (&self->cache[i].dmg);
    memset (self->cache, 0, sizeof self->cache);
    coupled_destroy (&self->coupled);
    engine_destroy (&self->engine);
    study_compiled_free (&self->area, &self->events, &self->n_events);
    study_clear (&self->study);
    self->have = false;
}

static void s_reply (runner_t *self, const runner_reply_t *r, zframe_t **result)
{
    zmsg_t *m = zmsg_new ();
    zmsg_addmem (m, r, sizeof *r);
    if (result && *result)
        zmsg_append (m, result);
    zmsg_send (&m, self->pipe);
}

static void s_do_study (runner_t *self, study_cmd_t *c)
{
    runner_reply_t r;
    memset (&r, 0, sizeof r);
    r.kind = RUNNER_READY;
    uint8_t got[32];
    s_drop_study (self);
    if (wire_sha256 (c->blob, c->len, got) != 0 || memcmp (got, c->hash, 32) != 0)
        snprintf (r.reason, sizeof r.reason, "study blob SHA-256 does not match its hash");
    else if (wire_study_unpack (c->blob, c->len, &self->study, &self->area, &self->events,
                                &self->n_events, r.reason, sizeof r.reason) == 0) {
        self->engine = engine_new (self->area, r.reason, sizeof r.reason);
        if (self->engine) {
            self->have = true;
            r.ok = 1;
            snprintf (r.study_id, sizeof r.study_id, "%s", self->study.id);
        }
        else
            s_drop_study (self);
    }
    free (c->blob);
    s_reply (self, &r, NULL);
}

static const damage_t *s_damage_for (runner_t *self, uint32_t event, const config_t *cfg,
                                   char *err, size_t err_len)
{
    const event_t *ev = &self->events[event];
    uint64_t key = damage_key (ev, cfg);
    slot_t *victim = &self->cache[0];
    for (int i = 0; i < RUNNER_DAMAGE_CACHE; i++) {
        slot_t *s = &self->cache[i];
        if (s->dmg && s->key == key && s->event == event) {
            s->used = ++self->clock;
            return s->dmg;
        }
        if (!s->dmg || (victim->dmg && s->used < victim->used))
            victim = s;
    }
    damage_destroy (&victim->dmg);
    victim->dmg = damage_new (engine_area (self->engine), ev, cfg, err, err_len);
    if (!victim->dmg)
        return NULL;
    victim->key = key;
    victim->event = event;
    victim->used = ++self->clock;
    return victim->dmg;
}

/* A unit must be for the loaded study and within its events, configs and
 * episodes. */
static int s_check_unit (const runner_t *self, const runner_unit_t *u, char *err, size_t err_len)
{
    const study_t *s = &self->study;
    if (!self->have)
        return err_fail (err, err_len, "no study loaded");
    if (strcmp (u->study_id, s->id) != 0)
        return err_fail (err, err_len,
                         "unit for study %s, this worker holds %s", u->study_id, s->id);
    if (u->event >= self->n_events || u->config >= s->n_configs || u->episode_count == 0
        || u->episode_start > s->episodes || u->episode_count > s->episodes - u->episode_start)
        return err_fail (err, err_len,
                         "unit out of range: event %u of %u, config %u of %u, episodes %u+%u of %u",
                         u->event, self->n_events, u->config, s->n_configs, u->episode_start,
                         u->episode_count, s->episodes);
    return 0;
}

/* Runs episode ep and fills r with its metrics, trajectory, per-feeder
 * customer-hours and, for a coupled configuration, its flood results. cfg
 * is the episode's configuration (its drawn values in place). */
static int s_episode (runner_t *self, const damage_t *dmg, const event_t *ev,
                      const config_t *cfg, uint32_t ep, Resil__EpisodeResult *r,
                      char *err, size_t err_len)
{
    uint64_t seed = self->study.seed;
    if (engine_run_episode (self->engine, dmg, ev, cfg, seed, ep, &self->res, err,
                            err_len) != 0)
        return -1;
    r->episode = ep;
    r->peak = self->res.peak;
    r->duration = self->res.duration;
    r->auc = self->res.auc;
    r->n_failed = self->res.n_failed;
    r->n_trajectory = self->res.n_traj;
    if (self->res.n_traj > 0) {
        r->trajectory = malloc (self->res.n_traj * sizeof (uint32_t));
        if (!r->trajectory)
            return err_fail (err, err_len, "worker out of memory");
        memcpy (r->trajectory, self->res.traj, self->res.n_traj * sizeof (uint32_t));
    }
    /* Per-feeder customer-hours feed the survey comparison (MODEL.md 8);
     * sparse, so an episode costs only the feeders it touched. */
    uint32_t nfh = 0;
    if (engine_feeder_hours (self->engine, &self->fh_ids, &self->fh_vals, &nfh,
                             &self->fh_cap, err, err_len) != 0)
        return -1;
    if (nfh > 0) {
        r->feeder_ids = malloc (nfh * sizeof (uint32_t));
        r->feeder_cust_hours = malloc (nfh * sizeof (double));
        if (!r->feeder_ids || !r->feeder_cust_hours)
            return err_fail (err, err_len, "worker out of memory");
        memcpy (r->feeder_ids, self->fh_ids, nfh * sizeof (uint32_t));
        memcpy (r->feeder_cust_hours, self->fh_vals, nfh * sizeof (double));
        r->n_feeder_ids = nfh;
        r->n_feeder_cust_hours = nfh;
    }
    if (cfg->flood && coupled_run (self->coupled, self->engine, cfg, seed, ev->name, ep,
                                   r, err, err_len) != 0)
        return -1;
    return 0;
}

/* Parameter uncertainty: draws episode ep's uncertain fields of base
 * (params.h) into *ep_cfg, records them in r, and finds the damage sampler
 * for them: the base's own when no damage field is uncertain, else the
 * cached sampler of the covering level (damage.h), or, for a draw beyond
 * the last level, one built for this episode alone into *own (which the
 * caller destroys after the episode). */
static const damage_t *s_draw_episode (runner_t *self, uint32_t event, const config_t *base,
                                       const damage_t *base_dmg, uint32_t ep,
                                       config_t *ep_cfg, damage_t **own,
                                       Resil__EpisodeResult *r, char *err, size_t err_len)
{
    const event_t *ev = &self->events[event];
    param_draw_t draws[PARAM_COUNT];
    int n = params_draw (base, self->study.seed, ev->name, ep, ep_cfg, draws);
    r->param_fields = malloc ((size_t) n * sizeof *r->param_fields);
    r->param_values = malloc ((size_t) n * sizeof *r->param_values);
    if (!r->param_fields || !r->param_values) {
        err_set (err, err_len, "worker out of memory");
        return NULL;
    }
    for (int i = 0; i < n; i++) {
        r->param_fields[i] = wire_str (param_name (draws[i].field));
        r->param_values[i] = draws[i].value;
    }
    r->n_param_fields = r->n_param_values = (size_t) n;
    if (!damage_uncertain (base))
        return base_dmg;
    config_t cover;
    if (damage_cover_config (base, ep_cfg, &cover) >= 0)
        return s_damage_for (self, event, &cover, err, err_len);
    *own = damage_new (engine_area (self->engine), ev, ep_cfg, err, err_len);
    return *own;
}

/* The unit's Result envelope, packed into *out. */
static int s_pack_result (const runner_t *self, const runner_unit_t *u,
                          Resil__EpisodeResult **ptrs, zframe_t **out,
                          char *err, size_t err_len)
{
    Resil__UnitResult ur = RESIL__UNIT_RESULT__INIT;
    ur.unit_id = u->unit_id;
    ur.study_id = wire_str (u->study_id);
    ur.event = u->event;
    ur.config = u->config;
    ur.n_episodes = u->episode_count;
    ur.episodes = ptrs;
    ur.episode_start = u->episode_start;
    ur.episode_count = u->episode_count;
    ur.token.data = wire_bytes (u->token);
    ur.token.len = u->token_len;
    ur.worker = wire_str (self->name);
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_RESULT;
    env.result = &ur;
    *out = wire_pack (&env);
    if (!*out)
        return err_fail (err, err_len, "worker out of memory packing results");
    return 0;
}

/* Runs every episode of the unit and packs the UnitResult. Returns 0, or -1
 * with code and reason set; sets self->stop when told to end meanwhile. */
static int s_run (runner_t *self, const runner_unit_t *u, zframe_t **out, uint32_t *code,
                  char *err, size_t err_len)
{
    *code = WIRE_ERR_UNIT;
    if (s_check_unit (self, u, err, err_len) != 0)
        return -1;
    const config_t *cfg = &self->study.configs[u->config];
    const event_t *ev = &self->events[u->event];
    *code = WIRE_ERR_ENGINE;
    /* With uncertain damage fields each episode finds its own sampler. */
    bool uncertain = params_count (cfg) > 0;
    const damage_t *dmg = NULL;
    if (!damage_uncertain (cfg) && !(dmg = s_damage_for (self, u->event, cfg, err, err_len)))
        return -1;
    if (cfg->flood && !self->coupled) {
        self->coupled = coupled_new (self->area, err, err_len);
        if (!self->coupled)
            return -1;
    }
    uint32_t n = u->episode_count;
    Resil__EpisodeResult *eps = calloc (n, sizeof *eps);
    Resil__EpisodeResult **ptrs = calloc (n, sizeof *ptrs);
    int rc = -1;
    if (!eps || !ptrs) {
        err_set (err, err_len, "worker out of memory");
        goto out;
    }
    for (uint32_t i = 0; i < n; i++) {
        /* The only thing that can arrive while a unit runs is $TERM. */
        if (zsys_interrupted || (zsock_events (self->pipe) & ZMQ_POLLIN)) {
            self->stop = true;
            err_set (err, err_len, "interrupted");
            goto out;
        }
        resil__episode_result__init (&eps[i]);
        ptrs[i] = &eps[i];
        uint32_t ep = u->episode_start + i;
        if (!uncertain) {
            if (s_episode (self, dmg, ev, cfg, ep, &eps[i], err, err_len) != 0)
                goto out;
            continue;
        }
        config_t ep_cfg;
        damage_t *own = NULL;
        const damage_t *ep_dmg = s_draw_episode (self, u->event, cfg, dmg, ep, &ep_cfg, &own,
                                                 &eps[i], err, err_len);
        int erc = ep_dmg ? s_episode (self, ep_dmg, ev, &ep_cfg, ep, &eps[i], err, err_len) : -1;
        damage_destroy (&own);
        if (erc != 0)
            goto out;
    }
    rc = s_pack_result (self, u, ptrs, out, err, err_len);
out:
    for (uint32_t i = 0; eps && i < n; i++) {
        free (eps[i].trajectory);
        free (eps[i].feeder_ids);
        free (eps[i].feeder_cust_hours);
        free (eps[i].param_fields); /* the strings are param_name's */
        free (eps[i].param_values);
        coupled_result_free (&eps[i]);
    }
    free (eps);
    free (ptrs);
    return rc;
}

static void s_do_unit (runner_t *self, const runner_unit_t *u)
{
    runner_reply_t r;
    memset (&r, 0, sizeof r);
    r.kind = RUNNER_RESULT;
    r.unit_id = u->unit_id;
    zframe_t *frame = NULL;
    if (s_run (self, u, &frame, &r.code, r.reason, sizeof r.reason) == 0) {
        r.ok = 1;
        r.code = 0;
    }
    s_reply (self, &r, &frame);
    zframe_destroy (&frame);
}

void runner_actor (zsock_t *pipe, void *args)
{
    runner_t self;
    memset (&self, 0, sizeof self);
    self.pipe = pipe;
    self.name = args ? (const char *) args : "";
    zsock_signal (pipe, 0);
    while (!self.stop) {
        zmsg_t *m = zmsg_recv (pipe);
        if (!m)
            break;
        char *cmd = zmsg_popstr (m);
        zframe_t *body = zmsg_pop (m);
        size_t size = body ? zframe_size (body) : 0;
        if (!cmd || streq (cmd, "$TERM"))
            self.stop = true;
        else if (streq (cmd, "STUDY") && size == sizeof (study_cmd_t)) {
            study_cmd_t c;
            memcpy (&c, zframe_data (body), sizeof c);
            s_do_study (&self, &c);
        }
        else if (streq (cmd, "UNIT") && size == sizeof (runner_unit_t)) {
            runner_unit_t u;
            memcpy (&u, zframe_data (body), sizeof u);
            s_do_unit (&self, &u);
        }
        zstr_free (&cmd);
        zframe_destroy (&body);
        zmsg_destroy (&m);
    }
    s_drop_study (&self);
    episode_result_free (&self.res);
    free (self.fh_ids);
    free (self.fh_vals);
    wire_thread_stop ();
}

int runner_send_study (zsock_t *runner, uint8_t *blob, size_t len, const uint8_t hash[32])
{
    study_cmd_t c;
    memset (&c, 0, sizeof c);
    c.blob = blob;
    c.len = len;
    memcpy (c.hash, hash, 32);
    if (zsock_send (runner, "sb", "STUDY", &c, sizeof c) != 0) {
        free (blob);
        return -1;
    }
    return 0;
}

int runner_send_unit (zsock_t *runner, const runner_unit_t *unit)
{
    return zsock_send (runner, "sb", "UNIT", unit, sizeof *unit);
}

int runner_recv (zsock_t *runner, runner_reply_t *out, zframe_t **result)
{
    if (result)
        *result = NULL;
    zmsg_t *m = zmsg_recv (runner);
    if (!m)
        return -1;
    zframe_t *head = zmsg_pop (m);
    int rc = -1;
    if (head && zframe_size (head) == sizeof *out) {
        memcpy (out, zframe_data (head), sizeof *out);
        zframe_t *res = zmsg_pop (m);
        if (result)
            *result = res;
        else
            zframe_destroy (&res);
        rc = 0;
    }
    zframe_destroy (&head);
    zmsg_destroy (&m);
    return rc;
}
