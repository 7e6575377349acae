/*
 * fragility.h - wind fragility of one component in one hour (MODEL.md 3).
 *
 * For an intact, exposed (overhead) component with gust g at its patch:
 *     P_h = 1 - (1 - Phi((ln g - ln theta_eff) / beta)) ^ (L / L_ref)
 *     theta_eff = theta_kind / (F * (1 + k_v * v)).
 * The damage sampler works with the per-hour hazard -ln(1 - P_h), which is
 * additive over hours; it is computed here without the cancellation that
 * 1 - Phi(z) suffers for large z (erfc, and an asymptotic series where even
 * erfc underflows).
 *
 * Every function is pure: no state, no allocation.
 */
#ifndef RESIL_FRAGILITY_H
#define RESIL_FRAGILITY_H

#include "area.h"
#include "study.h"
#include <stdbool.h>
#include <stddef.h>

/* Checks the damage parameters of cfg (F, theta, beta, k_v, l_ref).
 * Returns 0, or -1 naming the bad field in err. */
int fragility_check_config (const config_t *cfg, char *err, size_t err_len);

/* Whether edge e of the area is exposed to wind under cfg. Services follow
 * cfg->services_overhead (the topology ablation switches every service drop
 * at once); other kinds follow area->edge_overhead. */
bool fragility_exposed (const area_t *area, const config_t *cfg, uint32_t e);

/* ln theta_eff for a component of the given kind and vegetation exposure. */
double fragility_ln_theta_eff (const config_t *cfg, int kind, double veg);

/* -ln(1 - Phi(z)), accurate for every finite z (about z^2/2 for large z,
 * about Phi(z) for very negative z). */
double fragility_neg_log_sf (double z);

/* Per-hour hazard from precomputed parts: scale = L / L_ref, ln_theta =
 * ln theta_eff, inv_beta = 1 / beta, ln_g = ln gust. The damage sampler
 * calls this both to sum hazards and to place a failure in an hour, so the
 * two always agree to the last bit. */
double fragility_hazard_core (double scale, double ln_theta, double inv_beta, double ln_g);

/* Per-hour hazard -ln(1 - P_h) of an exposed component; 0 when gust <= 0
 * or length is 0. Assumes cfg passed fragility_check_config. */
double fragility_hour_hazard (const config_t *cfg, int kind, double length,
                              double veg, double gust);

/* Per-hour failure probability P_h of an exposed component (1 - exp(-hazard),
 * computed with expm1). */
double fragility_hour_prob (const config_t *cfg, int kind, double length,
                            double veg, double gust);

#endif
