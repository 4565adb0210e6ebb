/* media_layers: the shadow-layer rules of participating media (METHOD.md,
 * "Participating media"), beside shadow_layers' rules for surfaces.
 *
 * A medium's name is an object, so it may be a caster, a catcher or
 * no-self-shadow. For a medium caster m:
 * - the first altered continuation segment through m (nothing assigned, m
 *   not encountered) decides: skip with p (m is vacuum for the rest of the
 *   path, which carries the product P of m's transmittance along that segment
 *   and every later one, and sends L (1 - P) / p to Shadow.m) or real with
 *   1 - p (weight 1 / (1 - p));
 * - a light connection of an altered path with nothing assigned that crosses
 *   m sends L Tr_m Tr_rest to I and L (1 - Tr_m) Tr_rest to Shadow.m (direct
 *   part), with no decision; several such media each get their share;
 * - references: invisible:m is vacuum after alteration begins, blackbody:m
 *   keeps its extinction and scatters nothing.
 * skipmode "both" decides media by the random choice (it is just as
 * unbiased). A caster group may not mix media and surfaces. */
#ifndef SL_MEDIA_LAYERS_H
#define SL_MEDIA_LAYERS_H

#include "layers/shadow_layers.h"

/* Marks the casters that are media; an error for groups that mix media and
 * surfaces. Called by shadow_config_init. */
sl_status media_layers_init(shadow_config *c);

/* How the path treats a medium on a segment. */
typedef enum media_mode {
    MEDIA_REAL,      /* scatters and absorbs */
    MEDIA_VACUUM,    /* absent: the invisible reference */
    MEDIA_ASSIGNED,  /* absent: the skipped caster (its transmittance goes into P) */
    MEDIA_ABSORBING, /* the blackbody reference: the same extinction, no scattering */
} media_mode;

/* A continuation segment is about to cross medium `mi` (scene.media index):
 * the skip decision when due (METHOD.md), with *beta weighted, and the mode.
 * c may be NULL (MEDIA_REAL). */
media_mode media_layers_segment(const shadow_config *c, shadow_path *p, int mi, rng *skip_rng,
                                vec3 *beta);
/* Multiplies P by the assigned medium's transmittance on one segment. */
static inline void media_layers_carry(shadow_path *p, vec3 tr)
{
    p->medium_tr = v3_mul(p->medium_tr, tr);
}

/* Transmittance classes of a light connection: class 0 holds the media that
 * are no casters, class k + 1 caster k. */
static inline int media_layers_class(const shadow_config *c, const scene *s, int mi)
{
    if (!c)
        return 0;
    int obj = s->media[mi].object;
    int k = obj >= 0 ? c->object_caster[obj] : -1;
    return k + 1;
}
#define MEDIA_LAYERS_CLASSES (SL_MAX_CASTERS + 1)

/* Emission found by the continuation ray: L (1 - P) when a medium caster is
 * assigned, else L. */
vec3 media_layers_emission(const shadow_config *c, const shadow_path *p, vec3 L);

/* Routes a light connection L (without transmittance) that reached its
 * light with destination d (shadow_connection_dest) and transmittance tr[k]
 * per class (c NULL: tr[0] only). */
void media_layers_route(const shadow_config *c, const shadow_path *p, film_sample *fs,
                        shadow_dest d, int light_idx, vec3 L, const vec3 *tr);

#endif
