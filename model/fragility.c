/*
 * fragility.c - wind fragility of one component in one hour (see fragility.h).
 */
#include "fragility.h"
#include "errmsg.h"

#include <math.h>
#include <stdio.h>

int fragility_check_config (const config_t *cfg, char *err, size_t err_len)
{
    if (!cfg)
        return err_fail (err, err_len, "fragility: NULL configuration");
    if (!(cfg->fragility_factor > 0.0) || !isfinite (cfg->fragility_factor))
        return err_fail (err, err_len, "%s.fragility_factor: must be a finite number > 0, got %g",
                         cfg->name, cfg->fragility_factor);
    for (int k = 0; k < KIND_COUNT; k++) {
        if (!(cfg->kind[k].theta > 0.0) || !isfinite (cfg->kind[k].theta))
            return err_fail (err, err_len,
                             "%s.fragility.%s.theta: must be a finite number > 0, got %g",
                             cfg->name, comp_kind_name (k), cfg->kind[k].theta);
        if (!(cfg->kind[k].beta > 0.0) || !isfinite (cfg->kind[k].beta))
            return err_fail (err, err_len,
                             "%s.fragility.%s.beta: must be a finite number > 0, got %g",
                             cfg->name, comp_kind_name (k), cfg->kind[k].beta);
    }
    /* Exposure v is in [0, 1]; k_v >= 0 keeps 1 + k_v v positive and makes
     * vegetation only ever weaken a span, as the model intends. */
    if (!(cfg->k_v >= 0.0) || !isfinite (cfg->k_v))
        return err_fail (err, err_len,
                         "%s.k_v: must be a finite number >= 0, got %g", cfg->name, cfg->k_v);
    if (!(cfg->l_ref > 0.0) || !isfinite (cfg->l_ref))
        return err_fail (err, err_len,
                         "%s.l_ref: must be a finite number > 0, got %g", cfg->name, cfg->l_ref);
    return 0;
}

bool fragility_exposed (const area_t *area, const config_t *cfg, uint32_t e)
{
    if (area->edge_kind[e] == KIND_SERVICE)
        return cfg->services_overhead;
    return area->edge_overhead[e] != 0;
}

double fragility_ln_theta_eff (const config_t *cfg, int kind, double veg)
{
    return log (cfg->kind[kind].theta) - log (cfg->fragility_factor) - log1p (cfg->k_v * veg);
}

double fragility_neg_log_sf (double z)
{
    if (z < 0.0) {
        /* 1 - Phi(z) = 1 - Phi(-|z|): the small term Phi(z) comes straight
         * from erfc, and log1p keeps its digits. */
        return -log1p (-0.5 * erfc (-z * M_SQRT1_2));
    }
    if (z < 37.0) {
        /* erfc(37/sqrt 2) is about 1e-300, still a normal double. */
        return -log (0.5 * erfc (z * M_SQRT1_2));
    }
    /* Mills-ratio series: ln Q(z) = -z^2/2 - ln z - ln sqrt(2 pi)
     *                               + ln(1 - 1/z^2 + 3/z^4 - 15/z^6). */
    double iz2 = 1.0 / (z * z);
    double series = 1.0 - iz2 * (1.0 - iz2 * (3.0 - 15.0 * iz2));
    return 0.5 * z * z + log (z) + 0.5 * log (2.0 * M_PI) - log (series);
}

double fragility_hazard_core (double scale, double ln_theta, double inv_beta, double ln_g)
{
    return scale * fragility_neg_log_sf ((ln_g - ln_theta) * inv_beta);
}

double fragility_hour_hazard (const config_t *cfg, int kind, double length,
                              double veg, double gust)
{
    if (!(gust > 0.0) || !(length > 0.0))
        return 0.0;
    return fragility_hazard_core (length / cfg->l_ref, fragility_ln_theta_eff (cfg, kind, veg),
                                  1.0 / cfg->kind[kind].beta, log (gust));
}

double fragility_hour_prob (const config_t *cfg, int kind, double length,
                            double veg, double gust)
{
    return -expm1 (-fragility_hour_hazard (cfg, kind, length, veg, gust));
}
