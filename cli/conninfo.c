/*
 * conninfo.c - where the resil front end finds its database (conninfo.h).
 */
#include "conninfo.h"
#include "db.h"
#include "log.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef RESIL_DATA_FROM_BIN
#error "RESIL_DATA_FROM_BIN (share/resil relative to bin/) is set by CMakeLists.txt"
#endif

/* The local-cluster script: $RESIL_LOCALDB when set, else localdb.sh in
 * share/resil beside this program's folder (<prefix>/bin/resil finds
 * <prefix>/share/resil/localdb.sh; the build tree has the same layout). No
 * path of the source tree is involved, so an installation works wherever
 * it is put. 0 / -1 with a message on stderr. */
static int s_find_script (char *path, size_t len)
{
    const char *env = getenv ("RESIL_LOCALDB");
    if (env && *env) {
        if ((size_t) snprintf (path, len, "%s", env) >= len) {
            fprintf (stderr, "resil: RESIL_LOCALDB is too long\n");
            return -1;
        }
        return 0;
    }
    char exe[PATH_MAX];
    ssize_t n = readlink ("/proc/self/exe", exe, sizeof exe - 1);
    if (n < 0) {
        fprintf (stderr, "resil: cannot tell where this program is (/proc/self/exe: %s); "
                         "set RESIL_LOCALDB to scripts/localdb.sh or give --db CONNINFO\n",
                 strerror (errno));
        return -1;
    }
    exe[n] = '\0';
    char *slash = strrchr (exe, '/');
    if (slash)
        *slash = '\0';
    char joined[PATH_MAX + 64];
    if ((size_t) snprintf (joined, sizeof joined, "%s/%s/localdb.sh", exe, RESIL_DATA_FROM_BIN)
        >= sizeof joined) {
        fprintf (stderr, "resil: the path of this program is too long\n");
        return -1;
    }
    /* Canonical when it exists, so that a message names a plain path. */
    char canon[PATH_MAX];
    const char *best = realpath (joined, canon) ? canon : joined;
    if ((size_t) snprintf (path, len, "%s", best) >= len) {
        fprintf (stderr, "resil: the path of this program is too long\n");
        return -1;
    }
    return 0;
}

/* Runs `bash script start data_dir` without a shell (so that no path needs
 * quoting) and reads the first line of its stdout into buf; its stderr is
 * ours. 0 / -1 with a message on stderr. */
static int s_run_script (const char *script, const char *data_dir, char *buf, size_t len)
{
    int fds[2];
    if (pipe (fds) != 0) {
        fprintf (stderr, "resil: cannot run %s: %s\n", script, strerror (errno));
        return -1;
    }
    fflush (NULL);
    pid_t pid = fork ();
    if (pid < 0) {
        fprintf (stderr, "resil: cannot run %s: %s\n", script, strerror (errno));
        close (fds[0]);
        close (fds[1]);
        return -1;
    }
    if (pid == 0) {
        close (fds[0]);
        if (dup2 (fds[1], STDOUT_FILENO) < 0)
            _exit (127);
        close (fds[1]);
        execlp ("bash", "bash", script, "start", data_dir, (char *) NULL);
        /* Only async-signal-safe calls between fork and exec. */
        static const char msg[] = "resil: cannot run bash (is it installed?)\n";
        ssize_t ignored = write (STDERR_FILENO, msg, sizeof msg - 1);
        (void) ignored;
        _exit (127);
    }
    close (fds[1]);
    FILE *out = fdopen (fds[0], "r");
    buf[0] = '\0';
    if (!out)
        close (fds[0]);
    else {
        if (!fgets (buf, (int) len, out))
            buf[0] = '\0';
        /* Drain the rest, so the script never blocks on a full pipe. */
        char sink[256];
        while (fgets (sink, sizeof sink, out))
            ;
        fclose (out);
    }
    int status;
    while (waitpid (pid, &status, 0) < 0)
        if (errno != EINTR) {
            status = -1;
            break;
        }
    buf[strcspn (buf, "\n")] = '\0';
    if (status != 0 || !buf[0]) {
        fprintf (stderr, "resil: the local database did not start (see messages above)\n");
        return -1;
    }
    return 0;
}

/* Starts (or reuses) the local cluster under data_dir and returns its
 * conninfo in buf. 0 / -1 with a message on stderr. */
static int s_local_db (const char *data_dir, char *buf, size_t len)
{
    char script[PATH_MAX];
    if (s_find_script (script, sizeof script) != 0)
        return -1;
    if (access (script, R_OK) != 0) {
        fprintf (stderr,
                 "resil: cannot find the local-cluster script %s (%s); set RESIL_LOCALDB to "
                 "its path or give --db CONNINFO\n",
                 script, strerror (errno));
        return -1;
    }
    log_info ("starting local database", "data=%s", data_dir);
    return s_run_script (script, data_dir, buf, len);
}

int cli_conninfo (const char *db, const char *data, char *buf, size_t len)
{
    if (db) {
        snprintf (buf, len, "%s", db);
        return 0;
    }
    return s_local_db (data ? data : "var/pg", buf, len);
}

PGconn *cli_db_connect (const char *cmd, const char *db, const char *data, int migrate)
{
    char conninfo[2048], err[1024];
    if (cli_conninfo (db, data, conninfo, sizeof conninfo) != 0)
        return NULL;
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (conn && migrate && db_migrate (conn, err, sizeof err) != 0) {
        PQfinish (conn);
        conn = NULL;
    }
    if (!conn)
        fprintf (stderr, "resil %s: %s\n", cmd, err);
    return conn;
}

int cli_db_options (int argc, char **argv, int n_operands, void (*usage) (FILE *out),
                    const char **db, const char **data)
{
    static struct option opts[] = {{"db", required_argument, NULL, 'd'},
                                   {"data", required_argument, NULL, 'D'},
                                   {"help", no_argument, NULL, 'h'},
                                   {NULL, 0, NULL, 0}};
    *db = NULL;
    *data = getenv ("RESIL_DATA");
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': *db = optarg; break;
        case 'D': *data = optarg; break;
        case 'h': usage (stdout); return 0;
        default: usage (stderr); return 1;
        }
    }
    if (n_operands >= 0 ? argc - optind != n_operands : argc - optind < 1) {
        usage (stderr);
        return 1;
    }
    return -1;
}
