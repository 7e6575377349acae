/*
 * fuzz_wire_seeds.c - writes the seed corpus of fuzz_wire
 * (tests/fuzz/corpus/wire/): one packed Envelope of each body the programs
 * exchange, filled as the programs fill them, and the blob of the tiny
 * study (studies/tiny.json, compiled as the broker compiles it), each with
 * the selector byte fuzz_wire expects in front.
 *
 *   fuzz_wire_seeds SOURCE_DIR OUT_DIR
 *
 * An ordinary program (not a fuzzer), built with the harnesses.
 */
#include "compile.h"
#include "spec.h"
#include "wire.h"

#include <czmq.h>
#include <stdio.h>
#include <stdlib.h>

static const char *s_out;

/* Writes sel followed by len bytes to OUT_DIR/name. */
static void s_write (const char *name, uint8_t sel, const uint8_t *data, size_t len)
{
    char path[4096];
    snprintf (path, sizeof path, "%s/%s", s_out, name);
    FILE *f = fopen (path, "wb");
    if (!f || fputc (sel, f) == EOF || fwrite (data, 1, len, f) != len || fclose (f) != 0) {
        perror (path);
        exit (1);
    }
}

static void s_env (const char *name, Resil__Envelope *env)
{
    zframe_t *fr = wire_pack (env);
    if (!fr)
        exit (1);
    s_write (name, 0, zframe_data (fr), zframe_size (fr));
    zframe_destroy (&fr);
}

/* The blob of the study at SOURCE_DIR/rel, compiled as the broker compiles
 * it, written as seed name. 0 / -1. */
static int s_blob (const char *src, const char *rel, const char *name)
{
    char spec[4096], err[1024];
    snprintf (spec, sizeof spec, "%s/%s", src, rel);
    study_t st;
    area_t *area = NULL;
    event_t *events = NULL;
    uint32_t n_events = 0;
    uint8_t *blob = NULL, bhash[32];
    size_t len = 0;
    if (spec_load_file (spec, &st, err, sizeof err) != 0
        || study_compile (&st, NULL, &area, &events, &n_events, err, sizeof err) != 0
        || wire_study_pack (&st, area, events, n_events, &blob, &len, bhash, err, sizeof err)
               != 0) {
        fprintf (stderr, "fuzz_wire_seeds: %s\n", err);
        return -1;
    }
    s_write (name, 1, blob, len);
    free (blob);
    study_compiled_free (&area, &events, &n_events);
    study_clear (&st);
    return 0;
}

int main (int argc, char **argv)
{
    if (argc != 3) {
        fprintf (stderr, "usage: fuzz_wire_seeds SOURCE_DIR OUT_DIR\n");
        return 1;
    }
    s_out = argv[2];
    uint8_t hash[32] = {1, 2, 3}, token[32] = {9, 8, 7};

    Resil__Hello hello = RESIL__HELLO__INIT;
    hello.role = RESIL__ROLE__ROLE_WORKER;
    hello.name = "vm:42";
    hello.credit = 2;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HELLO;
    env.hello = &hello;
    s_env ("hello", &env);

    Resil__Welcome welcome = RESIL__WELCOME__INIT;
    welcome.study_id = "tiny-abcf784cac1a";
    welcome.blob_hash = (ProtobufCBinaryData) {32, hash};
    welcome.blob_size = 21012;
    welcome.heartbeat_ms = 200;
    welcome.lease_secret = (ProtobufCBinaryData) {32, token};
    env.body_case = RESIL__ENVELOPE__BODY_WELCOME;
    env.welcome = &welcome;
    s_env ("welcome", &env);

    Resil__BlobChunk chunk = RESIL__BLOB_CHUNK__INIT;
    chunk.blob_hash = (ProtobufCBinaryData) {32, hash};
    chunk.offset = 0;
    chunk.total = 3;
    chunk.data = (ProtobufCBinaryData) {3, hash};
    env.body_case = RESIL__ENVELOPE__BODY_BLOB_CHUNK;
    env.blob_chunk = &chunk;
    s_env ("blob_chunk", &env);

    Resil__WorkUnit work = RESIL__WORK_UNIT__INIT;
    work.unit_id = 7;
    work.study_id = "tiny-abcf784cac1a";
    work.blob_hash = (ProtobufCBinaryData) {32, hash};
    work.event = 1;
    work.config = 2;
    work.episode_start = 16;
    work.episode_count = 2;
    work.collector = "tcp://127.0.0.1:5556";
    work.token = (ProtobufCBinaryData) {32, token};
    env.body_case = RESIL__ENVELOPE__BODY_WORK;
    env.work = &work;
    s_env ("work", &env);

    uint32_t traj[] = {0, 40, 25, 3, 0}, fids[] = {0, 3}, flooded[] = {4, 9};
    double fch[] = {60.5, 7.5};
    uint8_t wkb[] = {1, 6, 0, 0, 0, 0, 0, 0, 0}; /* an empty MultiPolygon */
    Resil__EpisodeResult e1 = RESIL__EPISODE_RESULT__INIT, e2 = RESIL__EPISODE_RESULT__INIT;
    e1.episode = 16;
    e1.peak = 40;
    e1.duration = 3.5;
    e1.auc = 68;
    e1.n_failed = 3;
    e1.n_trajectory = 5;
    e1.trajectory = traj;
    e1.n_feeder_ids = e1.n_feeder_cust_hours = 2;
    e1.feeder_ids = fids;
    e1.feeder_cust_hours = fch;
    char *pfields[] = {"fragility_factor", "speed_kmh"};
    double pvalues[] = {0.8125, 37.5};
    e1.n_param_fields = e1.n_param_values = 2;
    e1.param_fields = pfields;
    e1.param_values = pvalues;
    e2.episode = 17;
    e2.has_flood = 1;
    e2.flood_cust_peak = 2;
    e2.flood_peak_hour = 2;
    e2.flood_peak_wkb = (ProtobufCBinaryData) {sizeof wkb, wkb};
    e2.n_flooded_customers = 2;
    e2.flooded_customers = flooded;
    Resil__EpisodeResult *eps[] = {&e1, &e2};
    Resil__UnitResult result = RESIL__UNIT_RESULT__INIT;
    result.unit_id = 7;
    result.study_id = "tiny-abcf784cac1a";
    result.event = 1;
    result.config = 2;
    result.n_episodes = 2;
    result.episodes = eps;
    result.worker = "vm:42";
    result.episode_start = 16;
    result.episode_count = 2;
    result.token = (ProtobufCBinaryData) {32, token};
    env.body_case = RESIL__ENVELOPE__BODY_RESULT;
    env.result = &result;
    s_env ("result", &env);

    Resil__Ack ack = RESIL__ACK__INIT;
    ack.unit_id = 7;
    ack.study_id = "tiny-abcf784cac1a";
    env.body_case = RESIL__ENVELOPE__BODY_ACK;
    env.ack = &ack;
    s_env ("ack", &env);

    Resil__Error error = RESIL__ERROR__INIT;
    error.code = 5;
    error.reason = "engine failed";
    error.unit_id = 7;
    env.body_case = RESIL__ENVELOPE__BODY_ERROR;
    env.error = &error;
    s_env ("error", &env);

    Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
    hb.seq = 12;
    env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
    env.heartbeat = &hb;
    s_env ("heartbeat", &env);

    /* The tiny study's blob, and one whose configurations have
     * distributions (the spec corpus's uncertain.json). */
    if (s_blob (argv[1], "studies/tiny.json", "study_blob_tiny") != 0
        || s_blob (argv[1], "tests/fuzz/corpus/spec/uncertain.json", "study_blob_uncertain") != 0)
        return 1;
    return 0;
}
