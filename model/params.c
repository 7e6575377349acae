/*
 * params.c - the fields a distribution may be put on, and their draw per
 * episode (see params.h).
 *
 * Every real-valued scalar field of a configuration is here except:
 *   - the per-kind beta: a component's failure probability is not monotone
 *     in beta (a larger beta raises it below theta_eff and lowers it
 *     above), so no failure sampler built once can cover a range of betas
 *     and each episode would rebuild the sampler of the whole area
 *     (damage.h, damage_cover_config); sweep beta instead;
 *   - crews, an integer count; the booleans and the named choices;
 *   - the [min, max] pairs (repair_hours, flood.grow_m, flood.shrink_m),
 *     which already are distributions U(min, max) of each repair or hour.
 * The spec parser refuses a distribution on any of them, saying which.
 */
#include "params.h"
#include "dist.h"
#include "rng.h"

#include <string.h>

static const struct {
    const char *name;
    size_t off;
} s_params[PARAM_COUNT] = {
    [PARAM_FRAGILITY_FACTOR] = {"fragility_factor", offsetof (config_t, fragility_factor)},
    [PARAM_THETA_PRIMARY] = {"fragility.primary.theta",
                             offsetof (config_t, kind) + KIND_PRIMARY * sizeof (kind_frag_t)
                                 + offsetof (kind_frag_t, theta)},
    [PARAM_THETA_LATERAL] = {"fragility.lateral.theta",
                             offsetof (config_t, kind) + KIND_LATERAL * sizeof (kind_frag_t)
                                 + offsetof (kind_frag_t, theta)},
    [PARAM_THETA_SECONDARY] = {"fragility.secondary.theta",
                               offsetof (config_t, kind) + KIND_SECONDARY * sizeof (kind_frag_t)
                                   + offsetof (kind_frag_t, theta)},
    [PARAM_THETA_SERVICE] = {"fragility.service.theta",
                             offsetof (config_t, kind) + KIND_SERVICE * sizeof (kind_frag_t)
                                 + offsetof (kind_frag_t, theta)},
    [PARAM_K_V] = {"k_v", offsetof (config_t, k_v)},
    [PARAM_L_REF] = {"l_ref", offsetof (config_t, l_ref)},
    [PARAM_SPEED_KMH] = {"speed_kmh", offsetof (config_t, speed_kmh)},
    [PARAM_SAFETY_GUST] = {"safety_gust", offsetof (config_t, safety_gust)},
    [PARAM_W_C] = {"hybrid.w_c", offsetof (config_t, w_c)},
    [PARAM_W_B] = {"hybrid.w_b", offsetof (config_t, w_b)},
    [PARAM_W_D] = {"hybrid.w_d", offsetof (config_t, w_d)},
    [PARAM_BACKLOG_RAMP_H] = {"hybrid.backlog_ramp_h", offsetof (config_t, backlog_ramp_h)},
    [PARAM_FLOOD_DELAY_H] = {"flood.delay_h", offsetof (config_t, flood_delay_h)},
    [PARAM_FRONT_MIN_M] = {"flood.front_min_m", offsetof (config_t, front_min_m)},
    [PARAM_FRONT_EXTRA_M] = {"flood.front_extra_m", offsetof (config_t, front_extra_m)},
    [PARAM_R_MAX_M] = {"flood.r_max_m", offsetof (config_t, r_max_m)},
};

const char *param_name (int p)
{
    return p >= 0 && p < PARAM_COUNT ? s_params[p].name : NULL;
}

int param_from_name (const char *name)
{
    for (int p = 0; name && p < PARAM_COUNT; p++)
        if (strcmp (name, s_params[p].name) == 0)
            return p;
    return -1;
}

int param_of_offset (size_t off)
{
    for (int p = 0; p < PARAM_COUNT; p++)
        if (s_params[p].off == off)
            return p;
    return -1;
}

double param_get (const config_t *c, int p)
{
    double v;
    memcpy (&v, (const char *) c + s_params[p].off, sizeof v);
    return v;
}

void param_set (config_t *c, int p, double v)
{
    memcpy ((char *) c + s_params[p].off, &v, sizeof v);
}

uint32_t param_stream (int p)
{
    return 0x80000000u | (uint32_t) (rng_hash_str (param_name (p)) & 0x7fffffffu);
}

int params_count (const config_t *c)
{
    int n = 0;
    for (int p = 0; p < PARAM_COUNT; p++)
        n += c->dist[p].kind != DIST_NONE;
    return n;
}

int params_draw (const config_t *base, uint64_t study_seed, const char *event_name,
                 uint32_t episode, config_t *out, param_draw_t draws[PARAM_COUNT])
{
    *out = *base;
    int n = 0;
    for (int p = 0; p < PARAM_COUNT; p++) {
        if (base->dist[p].kind == DIST_NONE)
            continue;
        rng_t r;
        rng_seed (&r, study_seed, event_name, episode, param_stream (p));
        double v = dist_sample (&base->dist[p], &r);
        param_set (out, p, v);
        draws[n].field = p;
        draws[n].value = v;
        n++;
    }
    return n;
}
