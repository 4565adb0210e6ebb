/* layer_names: the one place that names a layer's EXR channels and reads
 * them back.
 *
 * Two schemes. The default, "compositor", is the one Blender (layer.pass.
 * channel, split from the right), Nuke (layer.channel: its reader joins every
 * dot but the last with "_") and OpenImageIO all show as layers: at most one
 * dot between layer and pass above the channel, sub-layers joined with "_",
 * dots in caster names replaced by "_":
 *
 *   R G B                           the image
 *   Shadow.Glass.R                  a caster's shadow S
 *   Shadow.Glass_Light0.R           its part from light 0 (--split-lights)
 *   Shadow.Glass_Light0_Direct.R    ... crossed on the last segment (--split-direct)
 *   Shadow.Glass_Indirect.R         all lights, crossed earlier
 *   Scattered.Glass.R               --scattered
 *   Samples.Y                       samples per pixel (adaptive or interrupted renders)
 *
 * "paper" is the nested naming of the paper's implementation (and of files
 * written before): Shadow.Glass.Light0.Direct.R, caster names unchanged, and a
 * bare Samples channel. A file says its scheme in the header attribute
 * LAYER_NAMES_ATTR; the original caster names are in shadowlayers.casters.
 *
 * Adding a kind of layer: a layer_kind (before LAYER_OTHER), its prefix in
 * kind_prefix and its name in layer_names_kind_name (.c), its tests in
 * tests/test_layer_names.c; then the code that produces its contribution
 * registers it with layer_names_format. */
#ifndef SL_LAYER_NAMES_H
#define SL_LAYER_NAMES_H

#include <stdbool.h>
#include <stddef.h>

#include "base/error.h"

typedef enum layer_names_scheme {
    LAYER_NAMES_COMPOSITOR, /* the default */
    LAYER_NAMES_PAPER,
    LAYER_NAMES_ANY /* parsing only: guess from the name */
} layer_names_scheme;

typedef enum layer_kind {
    LAYER_IMAGE,     /* "" : channels R, G, B */
    LAYER_SHADOW,    /* Shadow.<caster>[sub-layer] */
    LAYER_SCATTERED, /* Scattered.<caster> */
    LAYER_SAMPLES,   /* one channel: samples per pixel */
    LAYER_OTHER      /* not a name this project writes */
} layer_kind;

typedef enum layer_part { LAYER_PART_ALL, LAYER_PART_DIRECT, LAYER_PART_INDIRECT } layer_part;

#define LAYER_NAMES_MAX 512
#define LAYER_NAMES_ATTR "shadowlayers.channelNames"

/* A layer, as parsed from a name. */
typedef struct layer_id {
    layer_kind kind;
    char caster[LAYER_NAMES_MAX]; /* as it appears in the name ("Glass_001") */
    int light;                    /* -1: all lights */
    layer_part part;
} layer_id;

/* "compositor" or "paper". */
const char *layer_names_scheme_name(layer_names_scheme s);
/* Parses a scheme's name (the value of --channel-names or of
 * LAYER_NAMES_ATTR); an unknown name is an error that lists both. */
sl_status layer_names_scheme_parse(const char *text, layer_names_scheme *out);
/* The scheme of a file from its LAYER_NAMES_ATTR value: NULL (files written
 * before the attribute existed) is "paper". */
layer_names_scheme layer_names_file_scheme(const char *attr_value);

/* A caster's name as it appears in channel names: dots become "_" in the
 * compositor scheme. Returns false when it does not fit in n bytes. */
bool layer_names_caster(layer_names_scheme s, const char *caster, char *buf, size_t n);

/* The layer's name, the part of its channel names before ".R"/".G"/".B":
 * "" for the image, "Shadow.Glass_Light0_Direct", ... caster is the original
 * name (it is converted here); light -1 and LAYER_PART_ALL for unsplit
 * layers. An error when it does not fit in n bytes. */
sl_status layer_names_format(layer_names_scheme s, layer_kind kind, const char *caster, int light,
                             layer_part part, char *buf, size_t n);

/* A kind's prefix with its dot ("Shadow."), "" for the image and others. */
const char *layer_names_prefix(layer_kind k);
/* "image", "shadow", "scattered", "samples", "other" (info --json). */
const char *layer_names_kind_name(layer_kind k);
/* "all", "direct", "indirect". */
const char *layer_names_part_name(layer_part p);

/* The full channel name of the samples-per-pixel channel: "Samples.Y", or
 * "Samples" in the paper scheme. */
const char *layer_names_samples_channel(layer_names_scheme s);

/* Parses a layer name (as layer_names_format writes it, either scheme):
 * fills *out and returns its kind (LAYER_OTHER for foreign names). With
 * LAYER_NAMES_ANY a name whose caster part holds a dot is read as "paper". */
layer_kind layer_names_parse(const char *layer, layer_names_scheme s, layer_id *out);

/* Splits a full channel name into its layer and component and parses the
 * layer: "Shadow.Glass_Light0.G" gives layer "Shadow.Glass_Light0",
 * component "G"; "R" gives the image; "Samples" or "Samples.Y" the samples.
 * layer and component must hold LAYER_NAMES_MAX bytes. Returns the kind. */
layer_kind layer_names_parse_channel(const char *channel, layer_names_scheme s, layer_id *out,
                                     char *layer, char *component);

/* Whether a caster's name as written in a file (channel_caster) is the
 * original name original: equal, or equal once converted for scheme s. */
bool layer_names_caster_matches(layer_names_scheme s, const char *channel_caster,
                                const char *original);

#endif
