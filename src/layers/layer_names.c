/* layer_names: channel names of the layers; the schemes are in layer_names.h. */
#include "layers/layer_names.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const scheme_names[] = {"compositor", "paper"};

/* The prefix of each kind that has one ("Shadow." for LAYER_SHADOW). */
static const char *kind_prefix(layer_kind k)
{
    switch (k) {
    case LAYER_SHADOW:
        return "Shadow";
    case LAYER_SCATTERED:
        return "Scattered";
    case LAYER_SAMPLES:
        return "Samples";
    default:
        return NULL;
    }
}

/* Between a caster and its sub-layers: "_" keeps one dot above the channel. */
static char separator(layer_names_scheme s)
{
    return s == LAYER_NAMES_PAPER ? '.' : '_';
}

const char *layer_names_scheme_name(layer_names_scheme s)
{
    return s == LAYER_NAMES_PAPER ? scheme_names[1] : scheme_names[0];
}

sl_status layer_names_scheme_parse(const char *text, layer_names_scheme *out)
{
    for (int i = 0; i < 2; i++)
        if (strcmp(text, scheme_names[i]) == 0) {
            *out = (layer_names_scheme)i;
            return SL_OK;
        }
    return error_msg("unknown channel names \"%s\" (compositor, paper)", text);
}

layer_names_scheme layer_names_file_scheme(const char *attr_value)
{
    return attr_value && strcmp(attr_value, scheme_names[0]) == 0 ? LAYER_NAMES_COMPOSITOR
                                                                  : LAYER_NAMES_PAPER;
}

bool layer_names_caster(layer_names_scheme s, const char *caster, char *buf, size_t n)
{
    size_t len = strlen(caster);
    if (len + 1 > n)
        return false;
    for (size_t i = 0; i <= len; i++)
        buf[i] = caster[i] == '.' && s != LAYER_NAMES_PAPER ? '_' : caster[i];
    return true;
}

sl_status layer_names_format(layer_names_scheme s, layer_kind kind, const char *caster, int light,
                             layer_part part, char *buf, size_t n)
{
    if (n == 0)
        return error_msg("layer name: no room");
    buf[0] = '\0';
    if (kind == LAYER_IMAGE)
        return SL_OK;
    const char *prefix = kind_prefix(kind);
    if (!prefix)
        return error_msg("layer name: unknown kind %d", (int)kind);
    if (kind == LAYER_SAMPLES) {
        snprintf(buf, n, "%s", prefix);
        return SL_OK;
    }
    char cn[LAYER_NAMES_MAX];
    if (!layer_names_caster(s, caster, cn, sizeof cn))
        return error_msg("caster name too long for a layer name: %.40s...", caster);
    char sep = separator(s);
    int w = snprintf(buf, n, "%s.%s", prefix, cn);
    if (w >= 0 && (size_t)w < n && kind == LAYER_SHADOW && light >= 0)
        w += snprintf(buf + w, n - (size_t)w, "%cLight%d", sep, light);
    if (w >= 0 && (size_t)w < n && kind == LAYER_SHADOW && part != LAYER_PART_ALL)
        w += snprintf(buf + w, n - (size_t)w, "%c%s", sep,
                      part == LAYER_PART_DIRECT ? "Direct" : "Indirect");
    if (w < 0 || (size_t)w >= n)
        return error_msg("layer name too long for caster %.40s...", caster);
    return SL_OK;
}

const char *layer_names_prefix(layer_kind k)
{
    switch (k) {
    case LAYER_SHADOW:
        return "Shadow.";
    case LAYER_SCATTERED:
        return "Scattered.";
    case LAYER_SAMPLES:
        return "Samples.";
    default:
        return "";
    }
}

const char *layer_names_kind_name(layer_kind k)
{
    static const char *const names[] = {"image", "shadow", "scattered", "samples", "other"};
    return k >= LAYER_IMAGE && k <= LAYER_OTHER ? names[k] : "other";
}

const char *layer_names_part_name(layer_part p)
{
    static const char *const names[] = {"all", "direct", "indirect"};
    return p >= LAYER_PART_ALL && p <= LAYER_PART_INDIRECT ? names[p] : "all";
}

const char *layer_names_samples_channel(layer_names_scheme s)
{
    return s == LAYER_NAMES_PAPER ? "Samples" : "Samples.Y";
}

static bool cut_suffix(const char *s, size_t *len, char sep, const char *word)
{
    size_t n = strlen(word);
    if (*len <= n + 1 || s[*len - n - 1] != sep || strncmp(s + *len - n, word, n) != 0)
        return false;
    *len -= n + 1;
    return true;
}

/* Splits "C[<sep>Light<i>][<sep>Direct|<sep>Indirect]" into *out. Only these
 * suffixes are sub-layers, so caster names may hold the separator. */
static void parse_caster(const char *name, char sep, layer_id *out)
{
    size_t len = strlen(name);
    out->light = -1;
    out->part = LAYER_PART_ALL;
    if (cut_suffix(name, &len, sep, "Direct"))
        out->part = LAYER_PART_DIRECT;
    else if (cut_suffix(name, &len, sep, "Indirect"))
        out->part = LAYER_PART_INDIRECT;
    size_t d = len;
    while (d > 0 && isdigit((unsigned char)name[d - 1]))
        d--;
    if (d < len && len - d < 9 && d > 6 && name[d - 6] == sep &&
        strncmp(name + d - 5, "Light", 5) == 0) {
        out->light = atoi(name + d);
        len = d - 6;
    }
    if (len >= sizeof out->caster)
        len = sizeof out->caster - 1;
    memcpy(out->caster, name, len);
    out->caster[len] = '\0';
}

layer_kind layer_names_parse(const char *layer, layer_names_scheme s, layer_id *out)
{
    memset(out, 0, sizeof *out);
    out->light = -1;
    out->kind = LAYER_OTHER;
    if (layer[0] == '\0')
        return out->kind = LAYER_IMAGE;
    if (strcmp(layer, "Samples") == 0)
        return out->kind = LAYER_SAMPLES;
    /* Every kind with a caster: "<prefix>.<caster>[sub-layer]". */
    for (int i = 0; i < LAYER_OTHER; i++) {
        layer_kind k = (layer_kind)i;
        const char *prefix = kind_prefix(k);
        if (!prefix || k == LAYER_SAMPLES)
            continue;
        size_t pl = strlen(prefix);
        if (strncmp(layer, prefix, pl) != 0 || layer[pl] != '.' || layer[pl + 1] == '\0')
            continue;
        const char *rest = layer + pl + 1;
        if (s == LAYER_NAMES_ANY)
            s = strchr(rest, '.') ? LAYER_NAMES_PAPER : LAYER_NAMES_COMPOSITOR;
        if (k == LAYER_SHADOW) /* only shadows have sub-layers */
            parse_caster(rest, separator(s), out);
        else
            snprintf(out->caster, sizeof out->caster, "%s", rest);
        if (out->caster[0] == '\0')
            return LAYER_OTHER;
        return out->kind = k;
    }
    return LAYER_OTHER;
}

layer_kind layer_names_parse_channel(const char *channel, layer_names_scheme s, layer_id *out,
                                     char *layer, char *component)
{
    const char *dot = strrchr(channel, '.');
    size_t plen = dot ? (size_t)(dot - channel) : 0;
    if (plen >= LAYER_NAMES_MAX)
        plen = LAYER_NAMES_MAX - 1;
    memcpy(layer, channel, plen);
    layer[plen] = '\0';
    snprintf(component, LAYER_NAMES_MAX, "%s", dot ? dot + 1 : channel);
    if (!dot && strcmp(channel, "Samples") == 0) { /* the paper's bare channel */
        snprintf(layer, LAYER_NAMES_MAX, "Samples");
        snprintf(component, LAYER_NAMES_MAX, "Y");
    }
    return layer_names_parse(layer, s, out);
}

bool layer_names_caster_matches(layer_names_scheme s, const char *channel_caster,
                                const char *original)
{
    if (strcmp(channel_caster, original) == 0)
        return true;
    char cn[LAYER_NAMES_MAX];
    return layer_names_caster(s, original, cn, sizeof cn) && strcmp(cn, channel_caster) == 0;
}
