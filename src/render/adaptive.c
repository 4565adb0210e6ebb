#include "render/adaptive.h"

#include <string.h>

void adaptive_init(adaptive *a, const render_options *o, sampler_desc *sd)
{
    memset(a, 0, sizeof *a);
    a->on = o->target_noise > 0;
    a->layers[a->nlayers++] = 0;
    if (a->on) {
        a->noise = (double)o->target_noise;
        a->min_spp = o->min_spp > 0 ? (uint32_t)o->min_spp : ADAPTIVE_DEFAULT_MIN_SPP;
        a->cap = o->max_spp > 0 ? (uint32_t)o->max_spp
                 : o->spp > 0   ? (uint32_t)o->spp
                                : ADAPTIVE_DEFAULT_MAX_SPP;
        if (a->min_spp > a->cap)
            a->min_spp = a->cap;
        sampler_desc_set_spp(sd, a->cap);
        return;
    }
    if (o->spp > 0)
        sampler_desc_set_spp(sd, (uint32_t)o->spp);
    /* A time budget alone renders as long as it lasts; with --spp, at most that. */
    a->cap = o->time_budget > 0 && o->spp <= 0 ? ADAPTIVE_BUDGET_CAP : (sd->spp ? sd->spp : 1);
}

void adaptive_add_layers(adaptive *a, const shadow_config *c)
{
    if (c->reference != REFERENCE_NONE)
        return;
    for (int k = 0; k < c->ncasters && a->nlayers < 1 + SL_MAX_CASTERS; k++)
        a->layers[a->nlayers++] = c->layer_shadow[k];
}

uint32_t adaptive_next_decision(const adaptive *a, uint32_t n)
{
    uint64_t b = a->min_spp;
    while (b <= n)
        b += b / 4 > 1 ? b / 4 : 1;
    return b > UINT32_MAX ? UINT32_MAX : (uint32_t)b;
}

/* A shadow layer's error is taken relative to the unshadowed value |I| + |S|
 * (what a composite I + kS can show): in an umbra that is the layer's own
 * relative error, while a faint layer in a bright pixel (rare paths, often
 * unseen in the first samples) does not hold the pixel forever. */
bool adaptive_converged(const adaptive *a, const film *f, int x, int y, uint32_t n)
{
    double main_mean, se = film_standard_error(f, 0, x, y, n, &main_mean);
    if (main_mean > 0 && se > a->noise * main_mean)
        return false;
    for (int k = 1; k < a->nlayers; k++) {
        double mean;
        se = film_standard_error(f, a->layers[k], x, y, n, &mean);
        if (mean > 0 && se > a->noise * (mean + main_mean))
            return false;
    }
    return true;
}
