/* check_names: layer and channel names for tests, through layers/layer_names
 * (never spelt out), so the tests follow the default scheme. */
#ifndef SL_CHECK_NAMES_H
#define SL_CHECK_NAMES_H

#include <stdio.h>

#include "layers/layer_names.h"

/* The default scheme's name of a layer; light -1 and LAYER_PART_ALL for an
 * unsplit one. A pointer into one of 16 rotating buffers. */
static inline const char *check_layer_in(layer_names_scheme s, layer_kind kind, const char *caster,
                                         int light_idx, layer_part part)
{
    static char bufs[16][LAYER_NAMES_MAX];
    static int next;
    char *b = bufs[next++ % 16];
    if (layer_names_format(s, kind, caster, light_idx, part, b, LAYER_NAMES_MAX) != SL_OK)
        b[0] = '\0';
    return b;
}

static inline const char *check_layer(layer_kind kind, const char *caster, int light_idx,
                                      layer_part part)
{
    return check_layer_in(LAYER_NAMES_COMPOSITOR, kind, caster, light_idx, part);
}

/* Shadow.<caster> */
static inline const char *check_shadow(const char *caster)
{
    return check_layer(LAYER_SHADOW, caster, -1, LAYER_PART_ALL);
}

#endif
