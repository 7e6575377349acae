/*
 * metrics.c - episode metrics from the customers-out step function (see
 * metrics.h). One pass for the scalars, one for the hour marks; cost is
 * linear in change points plus hours, whatever the size of the area.
 */
#include "metrics.h"
#include "errmsg.h"
#include "vec.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>

int metrics_compute (const step_t *steps, size_t n, episode_result_t *out,
                     char *err, size_t err_len)
{
    double peak = 0.0, auc = 0.0;
    double first_out = -1.0, last_restore = -1.0;
    uint64_t cur = 0;
    double cur_t = 0.0;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite (steps[i].t) || steps[i].t < 0.0 || (i > 0 && steps[i].t < steps[i - 1].t))
            return err_fail (err, err_len,
                             "metrics: change point %zu at time %g is out of order", i, steps[i].t);
        if (steps[i].out > UINT32_MAX)
            return err_fail (err, err_len,
                             "metrics: %llu customers out exceeds the 32-bit trajectory",
                             (unsigned long long) steps[i].out);
        if (i > 0)
            auc += (double) cur * (steps[i].t - cur_t);
        /* Only the last point at a time holds for a non-zero span; the
         * peak and the transitions are judged on those values. */
        bool holds = (i + 1 == n) || steps[i + 1].t > steps[i].t;
        if (!holds) {
            cur = steps[i].out;
            cur_t = steps[i].t;
            continue;
        }
        cur = steps[i].out;
        cur_t = steps[i].t;
        if ((double) cur > peak)
            peak = (double) cur;
        if (cur > 0 && first_out < 0.0)
            first_out = cur_t;
        if (cur == 0 && first_out >= 0.0)
            last_restore = cur_t;
    }
    if (cur != 0)
        return err_fail (err, err_len, "metrics: step function ends with %llu customers out",
                         (unsigned long long) cur);
    out->peak = peak;
    out->auc = auc;
    out->duration = first_out >= 0.0 ? last_restore - first_out : 0.0;

    double end = first_out >= 0.0 ? ceil (last_restore) : 0.0;
    if (end > (double) (UINT32_MAX - 1))
        return err_fail (err, err_len,
                         "metrics: restoration at %g h is too long for a trajectory", last_restore);
    uint32_t marks = (uint32_t) end + 1;
    if (VEC_RESERVE (out->traj, out->traj_cap, marks) != 0)
        return err_fail (err, err_len, "metrics: out of memory for %u hour marks", marks);
    size_t k = 0;
    uint64_t v = 0;
    for (uint32_t m = 0; m < marks; m++) {
        while (k < n && steps[k].t <= (double) m)
            v = steps[k++].out;
        out->traj[m] = (uint32_t) v;
    }
    out->n_traj = marks;
    return 0;
}
