/*
 * export.c - `resil export opendss` (export.h): loads the area from PostGIS
 * and hands it to the OpenDSS writer.
 */
#include "export.h"
#include "conninfo.h"
#include "db_area.h"
#include "opendss.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { EXP_OK = 0, EXP_USAGE = 1, EXP_DB = 2, EXP_WRITE = 3 };

static void s_usage (FILE *out)
{
    fprintf (out,
             "usage: resil export opendss --area NAME [--db CONNINFO] [--data DIR] DIR\n"
             "\n"
             "Writes the stored area NAME as an OpenDSS model into DIR (created when\n"
             "missing): Master.dss, Lines.dss, Services.dss, Transformers.dss, Loads.dss,\n"
             "Buscoords.dss. `resil import opendss --name N --srid S DIR/Master.dss` reads\n"
             "it back into the same network (docs/import-opendss.md, Export).\n"
             "\n"
             "exit codes: 0 written, 1 bad usage or unknown area, 2 database error,\n"
             "            3 a file could not be written\n");
}

int cmd_export (int argc, char **argv)
{
    if (argc < 2 || strcmp (argv[1], "opendss") != 0) {
        if (argc >= 2 && (!strcmp (argv[1], "--help") || !strcmp (argv[1], "-h"))) {
            s_usage (stdout);
            return EXP_OK;
        }
        s_usage (stderr);
        return EXP_USAGE;
    }
    argc--;
    argv++;
    static struct option opts[] = {{"area", required_argument, NULL, 'a'},
                                   {"db", required_argument, NULL, 'd'},
                                   {"data", required_argument, NULL, 'D'},
                                   {"help", no_argument, NULL, 'h'},
                                   {NULL, 0, NULL, 0}};
    const char *area_name = NULL, *db = NULL, *data = getenv ("RESIL_DATA");
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'a': area_name = optarg; break;
        case 'd': db = optarg; break;
        case 'D': data = optarg; break;
        case 'h': s_usage (stdout); return EXP_OK;
        default: s_usage (stderr); return EXP_USAGE;
        }
    }
    if (!area_name || optind != argc - 1) {
        fprintf (stderr, "resil export opendss: needs --area NAME and one folder\n");
        return EXP_USAGE;
    }
    const char *dir = argv[optind];
    PGconn *conn = cli_db_connect ("export", db, data, 1);
    if (!conn)
        return EXP_DB;
    char err[1024];
    area_t *a = NULL;
    if (db_load_area (conn, area_name, &a, NULL, err, sizeof err) != 0) {
        fprintf (stderr, "resil export opendss: %s\n", err);
        int up = PQstatus (conn) == CONNECTION_OK;
        PQfinish (conn);
        return up ? EXP_USAGE : EXP_DB;
    }
    PQfinish (conn);
    int code = EXP_OK;
    if (opendss_export (a, dir, err, sizeof err) != 0) {
        fprintf (stderr, "resil export opendss: %s\n", err);
        code = EXP_WRITE;
    } else
        printf ("exported: %s\narea: %s\nsrid: %d\nnodes: %u\ncomponents: %u\nfeeders: %u\n"
                "customer_points: %u\nmaster: %s/Master.dss\n",
                area_name, a->name, (int) a->srid, a->n_nodes, a->n_edges, a->n_feeders,
                a->n_customers, dir);
    area_destroy (&a);
    return code;
}
