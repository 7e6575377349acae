/*
 * fuzz_util.h - what the file-reading harnesses share: the fuzzer's input
 * written to a file in a folder of this process, as the readers take paths.
 *
 * Header-only, like tests/testutil.h: each harness is one program.
 */
#ifndef RESIL_FUZZ_UTIL_H
#define RESIL_FUZZ_UTIL_H

#include "opendss.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The process's scratch folder (created on first use, under $TMPDIR or
 * /tmp), or NULL. */
static inline const char *fz_dir (void)
{
    static char dir[512];
    if (!dir[0]) {
        const char *t = getenv ("TMPDIR");
        snprintf (dir, sizeof dir, "%s/resil-fuzz-XXXXXX", t && *t ? t : "/tmp");
        if (!mkdtemp (dir)) {
            perror ("fuzz: mkdtemp");
            abort ();
        }
    }
    return dir;
}

/* Writes len bytes to fz_dir ()/name and returns the path (static). */
static inline const char *fz_write (const char *name, const uint8_t *data, size_t len)
{
    static char path[2][640];
    static int next;
    char *p = path[next++ % 2];
    snprintf (p, sizeof path[0], "%s/%s", fz_dir (), name);
    FILE *f = fopen (p, "wb");
    if (!f || (len && fwrite (data, 1, len, f) != len) || fclose (f) != 0) {
        perror ("fuzz: writing the input");
        abort ();
    }
    return p;
}

/* Splits the input at the first line "#--next-file--" into a first part and
 * the rest (*rest_len 0 and *rest NULL when there is none), so that one
 * input can hold a script and the file it names. */
static inline size_t fz_split (const uint8_t *data, size_t len, const uint8_t **rest,
                               size_t *rest_len)
{
    static const char mark[] = "\n#--next-file--\n";
    size_t m = sizeof mark - 1;
    *rest = NULL;
    *rest_len = 0;
    for (size_t i = 0; len >= m && i <= len - m; i++)
        if (memcmp (data + i, mark, m) == 0) {
            *rest = data + i + m;
            *rest_len = len - i - m;
            return i + 1;
        }
    return len;
}

/* A small area of the harness's own, imported once from an OpenDSS circuit
 * written here (two lines, a switch, a transformer, a load; no sewer
 * layer), for the readers that attach to an area. Caller owns it. */
static inline area_t *fz_small_area (void)
{
    static const char circuit[] =
        "Clear\n"
        "New Circuit.fz basekv=12.47 bus1=src pu=1.0\n"
        "New Line.L1 bus1=src bus2=a length=1 units=km\n"
        "New Line.L2 bus1=a bus2=b length=500 units=m\n"
        "New Line.S1 bus1=b bus2=c switch=y\n"
        "New Transformer.T1 buses=[c, lv] kVs=[12.47, 0.24] kVAs=[50, 50]\n"
        "New Load.Ld1 bus1=lv kW=10 kV=0.24\n"
        "Buscoords area_xy.csv\n";
    static const char coords[] = "src, 0, 0\na, 1000, 0\nb, 1500, 0\nc, 1500, 10\nlv, 1510, 20\n";
    fz_write ("area_xy.csv", (const uint8_t *) coords, sizeof coords - 1);
    const char *master = fz_write ("area.dss", (const uint8_t *) circuit, sizeof circuit - 1);
    char err[1024];
    area_t *a = opendss_import (master, NULL, NULL, err, sizeof err);
    if (!a) {
        fprintf (stderr, "fuzz: the harness's own area: %s\n", err);
        abort ();
    }
    return a;
}

#endif
