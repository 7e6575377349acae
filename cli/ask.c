/*
 * ask.c - one request to a running broker (see ask.h).
 */
#include "ask.h"

#include <czmq.h>
#include <stdio.h>

/* How long to wait for the broker's answer. */
#define ASK_TIMEOUT_MS 5000

Resil__Envelope *cli_ask_broker (const char *cmd, const char *endpoint,
                                 const trust_args_t *keys, const Resil__Envelope *req,
                                 int want)
{
    char err[512];
    trust_t *trust = trust_new (keys, TRUST_ROLE_OPERATOR, err, sizeof err);
    if (!trust) {
        fprintf (stderr, "resil %s: %s\n", cmd, err);
        return NULL;
    }
    Resil__Envelope *in = NULL;
    zsock_t *sock = zsock_new (ZMQ_DEALER);
    if (!sock || trust_client (trust, sock, NULL, err, sizeof err) != 0) {
        fprintf (stderr, "resil %s: %s\n", cmd, sock ? err : "cannot make a socket");
        goto out;
    }
    zsock_set_linger (sock, 0);
    zsock_set_maxmsgsize (sock, WIRE_MAX_FROM_BROKER);
    zsock_set_sndtimeo (sock, ASK_TIMEOUT_MS);
    zsock_set_rcvtimeo (sock, ASK_TIMEOUT_MS);
    if (zsock_connect (sock, "%s", endpoint) != 0) {
        fprintf (stderr, "resil %s: cannot connect to %s\n", cmd, endpoint);
        goto out;
    }
    if (wire_send (sock, req) != 0) {
        fprintf (stderr, "resil %s: could not send to %s\n", cmd, endpoint);
        goto out;
    }
    zframe_t *frame = zframe_recv (sock);
    if (!frame) {
        fprintf (stderr, "resil %s: no answer from %s within %d s (is it running, and are "
                         "the keys right?)\n", cmd, endpoint, ASK_TIMEOUT_MS / 1000);
        goto out;
    }
    in = wire_unpack (frame, err, sizeof err);
    zframe_destroy (&frame);
    if (!in)
        fprintf (stderr, "resil %s: bad answer from %s: %s\n", cmd, endpoint, err);
    else if ((int) in->body_case != want) {
        if (in->body_case == RESIL__ENVELOPE__BODY_ERROR)
            fprintf (stderr, "resil %s: the broker refused: %s\n", cmd,
                     in->error->reason ? in->error->reason : "");
        else
            fprintf (stderr, "resil %s: unexpected %s from %s\n", cmd, wire_body_name (in),
                     endpoint);
        wire_free (in);
        in = NULL;
    }
out:
    zsock_destroy (&sock);
    trust_destroy (&trust);
    return in;
}
