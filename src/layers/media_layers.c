#include "layers/media_layers.h"

static inline uint64_t bit(int c)
{
    return 1ull << c;
}

sl_status media_layers_init(shadow_config *c)
{
    const scene *s = c->s;
    c->medium_casters = 0;
    for (int i = 0; i < s->nmedia; i++) {
        int obj = s->media[i].object;
        int k = obj >= 0 ? c->object_caster[obj] : -1;
        if (k >= 0)
            c->medium_casters |= bit(k);
    }
    for (int i = 0; i < s->nshapes; i++) {
        int k = shadow_caster_of_shape(c, s, i);
        if (k >= 0 && (c->medium_casters & bit(k)))
            return error_at(s->shapes[i].loc,
                            "caster \"%s\" holds both a medium and surfaces (this shape); media "
                            "and surfaces cannot share a shadow layer",
                            c->caster_names[k]);
    }
    return SL_OK;
}

/* The mode of caster medium k for a path, without deciding. */
static media_mode mode_of(const shadow_config *c, const shadow_path *p, int k)
{
    if (k < 0 || !p->altered)
        return MEDIA_REAL;
    if (c->reference != REFERENCE_NONE) {
        if (k != c->reference_caster || (p->encountered & bit(k)))
            return MEDIA_REAL;
        return c->reference == REFERENCE_INVISIBLE ? MEDIA_VACUUM : MEDIA_ABSORBING;
    }
    return p->assigned == k ? MEDIA_ASSIGNED : MEDIA_REAL;
}

media_mode media_layers_segment(const shadow_config *c, shadow_path *p, int mi, rng *skip_rng,
                                vec3 *beta)
{
    if (!c)
        return MEDIA_REAL;
    int k = media_layers_class(c, c->s, mi) - 1;
    if (k < 0 || !p->altered || c->reference != REFERENCE_NONE || p->assigned >= 0 ||
        (p->encountered & bit(k)))
        return mode_of(c, p, k);
    p->encountered |= bit(k);
    if (p->skips >= c->max_skips)
        return MEDIA_REAL;
    if (rng_float(skip_rng) < c->skip_prob) {
        p->assigned = k;
        p->skips++;
        p->skipped_here = true;
        p->medium_tr = v3s(1);
        *beta = v3_scale(*beta, 1.0f / c->skip_prob);
        return MEDIA_ASSIGNED;
    }
    *beta = v3_scale(*beta, 1.0f / (1.0f - c->skip_prob));
    return MEDIA_REAL;
}

static bool medium_assigned(const shadow_config *c, const shadow_path *p)
{
    return c && p->assigned >= 0 && (c->medium_casters & bit(p->assigned));
}

vec3 media_layers_emission(const shadow_config *c, const shadow_path *p, vec3 L)
{
    if (!medium_assigned(c, p))
        return L;
    return v3_mul(L, v3_sub(v3s(1), p->medium_tr));
}

void media_layers_route(const shadow_config *c, const shadow_path *p, film_sample *fs,
                        shadow_dest d, int light_idx, vec3 L, const vec3 *tr)
{
    if (d.layer == SL_NONE)
        return;
    if (!c) {
        shadow_route(c, p, fs, d, light_idx, v3_mul(L, tr[0]));
        return;
    }
    /* f[k]: what class k does to the connection in this path's world */
    vec3 all = tr[0];
    uint64_t split = 0; /* undecided medium casters the connection crossed */
    bool may_split = p->altered && c->reference == REFERENCE_NONE && p->assigned < 0;
    for (int k = 0; k < c->ncasters; k++) {
        vec3 t = tr[k + 1];
        if (t.x == 1 && t.y == 1 && t.z == 1)
            continue;
        media_mode m = mode_of(c, p, k);
        if (m == MEDIA_VACUUM || m == MEDIA_ASSIGNED)
            continue;
        all = v3_mul(all, t);
        if (may_split && (c->medium_casters & bit(k)) && !(p->encountered & bit(k)))
            split |= bit(k);
    }
    if (medium_assigned(c, p)) {
        vec3 P = v3_mul(p->medium_tr, tr[p->assigned + 1]);
        shadow_route(c, p, fs, d, light_idx, v3_mul(v3_mul(L, all), v3_sub(v3s(1), P)));
        return;
    }
    shadow_route(c, p, fs, d, light_idx, v3_mul(L, all));
    if (d.layer != SL_MAIN)
        return;
    for (int k = 0; split; k++) {
        if (!(split & bit(k)))
            continue;
        split &= ~bit(k);
        /* T_k's world: every class but k; B_k's (and I's): all of them */
        vec3 rest = tr[0];
        for (int j = 0; j < c->ncasters; j++) {
            media_mode m = mode_of(c, p, j);
            if (j != k && m != MEDIA_VACUUM && m != MEDIA_ASSIGNED)
                rest = v3_mul(rest, tr[j + 1]);
        }
        vec3 t = tr[k + 1];
        shadow_dest dk = {k, true};
        shadow_route(c, p, fs, dk, light_idx, v3_mul(v3_mul(L, rest), v3_sub(v3s(1), t)));
    }
}
