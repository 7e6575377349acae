/*
 * conninfo.c - where the resil front end finds its database (conninfo.h).
 */
#include "conninfo.h"
#include "log.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Starts (or reuses) the local cluster with scripts/localdb.sh and returns
 * its conninfo in buf. 0 / -1 with a message on stderr. */
static int s_local_db (const char *data_dir, char *buf, size_t len)
{
    const char *script = getenv ("RESIL_LOCALDB");
    char path[4096];
    if (!script) {
        snprintf (path, sizeof path, "%s/scripts/localdb.sh", RESIL_SOURCE_DIR);
        script = path;
    }
    if (access (script, R_OK) != 0) {
        fprintf (stderr, "resil: cannot find %s (%s); give --db CONNINFO instead\n", script,
                 strerror (errno));
        return -1;
    }
    char cmd[8192];
    snprintf (cmd, sizeof cmd, "bash '%s' start '%s'", script, data_dir);
    log_info ("starting local database", "data=%s", data_dir);
    FILE *p = popen (cmd, "r");
    if (!p) {
        fprintf (stderr, "resil: cannot run %s: %s\n", script, strerror (errno));
        return -1;
    }
    buf[0] = '\0';
    if (!fgets (buf, (int) len, p))
        buf[0] = '\0';
    int rc = pclose (p);
    buf[strcspn (buf, "\n")] = '\0';
    if (rc != 0 || !buf[0]) {
        fprintf (stderr, "resil: the local database did not start (see messages above)\n");
        return -1;
    }
    return 0;
}

int cli_conninfo (const char *db, const char *data, char *buf, size_t len)
{
    if (db) {
        snprintf (buf, len, "%s", db);
        return 0;
    }
    return s_local_db (data ? data : "var/pg", buf, len);
}
