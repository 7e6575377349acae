/*
 * keygen.c - `resil keygen`: writes one CURVE certificate per NAME for a
 * broker, a collector, workers or operators (resil status) (trust_keygen), and says where each half
 * goes (docs/security.md).
 */
#include "keygen.h"

#include "trust.h"

#include <getopt.h>
#include <stdio.h>

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil keygen [--dir DIR] broker|collector|worker|operator NAME...\n"
             "\n"
             "Writes DIR/NAME.key (public: copy it to the allow-list directory of the\n"
             "programs it connects to, and the broker's to every client as --broker-key)\n"
             "and DIR/NAME.key_secret (mode 0600: it stays on the machine of the program\n"
             "that uses it, as --cert). The role is written into the certificate; the\n"
             "broker and the collectors admit each peer only in its role. Existing files\n"
             "are never overwritten.\n"
             "\n"
             "  --dir DIR   where to write (default: the current directory)\n");
}

int cmd_keygen (int argc, char **argv)
{
    static struct option opts[] = {{"dir", required_argument, NULL, 'd'},
                                   {"help", no_argument, NULL, 'h'},
                                   {NULL, 0, NULL, 0}};
    const char *dir = ".";
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': dir = optarg; break;
        case 'h': s_usage (stdout); return 0;
        default: s_usage (stderr); return 1;
        }
    }
    if (argc - optind < 2) {
        s_usage (stderr);
        return 1;
    }
    const char *role_name = argv[optind];
    trust_role_t role = trust_role_from_name (role_name);
    if (role == TRUST_ROLE_NONE) {
        fprintf (stderr, "resil keygen: role must be broker, collector, worker or operator, got '%s'\n",
                 role_name);
        return 1;
    }
    for (int i = optind + 1; i < argc; i++) {
        char err[512];
        if (trust_keygen (dir, argv[i], role, err, sizeof err) != 0) {
            fprintf (stderr, "resil keygen: %s\n", err);
            return 1;
        }
        printf ("%s/%s.key\n", dir, argv[i]);
    }
    return 0;
}
