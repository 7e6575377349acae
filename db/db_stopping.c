/*
 * db_stopping.c - the first n stored episodes of one (event, configuration)
 * of a study, for the broker's adaptive stopping (db.h, db_first_episodes).
 */
#include "db.h"
#include "db_int.h"
#include "errmsg.h"

#include <stdio.h>
#include <stdlib.h>

int db_first_episodes (PGconn *conn, const char *study_id, uint32_t event, uint32_t config,
                       uint32_t n, double *vals[3], uint32_t *got, char *err, size_t err_len)
{
    char e[16], c[16], k[16];
    snprintf (e, sizeof e, "%u", event);
    snprintf (c, sizeof c, "%u", config);
    snprintf (k, sizeof k, "%u", n);
    const char *p[4] = {study_id, e, c, k};
    PGresult *r = db_exec_params (conn,
                                  "SELECT peak, duration, auc FROM resil.episodes "
                                  "WHERE study_id = $1 AND event_idx = $2 AND config_idx = $3 "
                                  "AND episode < $4 ORDER BY episode",
                                  4, p, "stopping: reading a cell's first episodes", err, err_len);
    if (!r)
        return -1;
    uint32_t rows = (uint32_t) PQntuples (r);
    *got = rows;
    for (uint32_t i = 0; i < rows && i < n; i++)
        for (int m = 0; m < 3; m++)
            vals[m][i] = strtod (PQgetvalue (r, (int) i, m), NULL);
    PQclear (r);
    return 0;
}
