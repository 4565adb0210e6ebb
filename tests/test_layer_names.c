/* Channel names (layers/layer_names): both schemes round-trip; a render in
 * the compositor scheme holds the same pixels as one in the paper scheme,
 * channel for channel; Nuke's channel-name rule (from Foundry's published
 * ExrChannelNameToNuke) maps every channel of the default scheme to a layer,
 * RGB layers to red/green/blue, and the paper scheme's sub-layers to
 * something else; composite reads both schemes and original caster names;
 * `split` writes every layer bit for bit. */
#include <ctype.h>

#include "check.h"
#include "check_compositors.h"
#include "check_names.h"
#include "tools/composite.h"

/* ---- Nuke's rule, as Foundry documents ExrChannelNameToNuke: split at the
 * first two dots (the rest stays one part); drop leading digits of each
 * part and empty parts; non-alphanumerics become '_'; all parts but the last
 * joined with '_' are the layer, the last the channel; R/G/B/A (any case
 * variant listed) become red/green/blue/alpha. */
typedef struct nuke_name {
    char layer[1024], chan[1024];
} nuke_name;

static void nuke_clean(const char *s, size_t len, char *out)
{
    size_t i = 0, k = 0;
    while (i < len && isdigit((unsigned char)s[i]))
        i++;
    for (; i < len; i++)
        out[k++] = isalnum((unsigned char)s[i]) ? s[i] : '_';
    out[k] = '\0';
}

static nuke_name nuke_map(const char *channel)
{
    nuke_name r = {"", ""};
    char parts[3][1024];
    int np = 0;
    const char *p = channel;
    while (np < 2) {
        const char *dot = strchr(p, '.');
        if (!dot)
            break;
        nuke_clean(p, (size_t)(dot - p), parts[np]);
        if (parts[np][0])
            np++;
        p = dot + 1;
    }
    nuke_clean(p, strlen(p), parts[np]);
    if (parts[np][0])
        np++;
    for (int i = 0; i + 1 < np; i++) {
        if (r.layer[0])
            strcat(r.layer, "_");
        strcat(r.layer, parts[i]);
    }
    if (np)
        snprintf(r.chan, sizeof r.chan, "%s", parts[np - 1]);
    static const char *const from[4][4] = {{"R", "r", "Red", "RED"},
                                           {"G", "g", "Green", "GREEN"},
                                           {"B", "b", "Blue", "BLUE"},
                                           {"A", "a", "Alpha", "ALPHA"}};
    static const char *const to[4] = {"red", "green", "blue", "alpha"};
    for (int c = 0; c < 4; c++)
        for (int v = 0; v < 4; v++)
            if (strcmp(r.chan, from[c][v]) == 0)
                snprintf(r.chan, sizeof r.chan, "%s", to[c]);
    return r;
}

static void test_nuke_rule_itself(void)
{
    /* The cases the issue reports, by the rule. */
    nuke_name a = nuke_map("Shadow.Glass.Light0.Direct.R");
    CHECK(strcmp(a.layer, "Shadow_Glass") == 0 && strcmp(a.chan, "Light0_Direct_R") == 0);
    nuke_name b = nuke_map("Samples");
    CHECK(b.layer[0] == '\0' && strcmp(b.chan, "Samples") == 0);
    nuke_name c = nuke_map("Shadow.Glass_Light0_Direct.R");
    CHECK(strcmp(c.layer, "Shadow_Glass_Light0_Direct") == 0 && strcmp(c.chan, "red") == 0);
    nuke_name d = nuke_map("G");
    CHECK(d.layer[0] == '\0' && strcmp(d.chan, "green") == 0);
}

/* ---- the module */

static void test_round_trip(void)
{
    static const layer_names_scheme schemes[2] = {LAYER_NAMES_COMPOSITOR, LAYER_NAMES_PAPER};
    static const char *const casters[] = {"Glass", "Glass.001", "Tall_Box", "A"};
    for (int s = 0; s < 2; s++)
        for (int c = 0; c < 4; c++)
            for (int light = -1; light < 12; light += 4)
                for (int part = 0; part < 3; part++) {
                    char name[LAYER_NAMES_MAX], cn[LAYER_NAMES_MAX];
                    CHECK(layer_names_format(schemes[s], LAYER_SHADOW, casters[c], light,
                                             (layer_part)part, name, sizeof name) == SL_OK);
                    layer_id id;
                    CHECK(layer_names_parse(name, schemes[s], &id) == LAYER_SHADOW);
                    CHECK(layer_names_caster(schemes[s], casters[c], cn, sizeof cn));
                    CHECK(strcmp(id.caster, cn) == 0 && id.light == light &&
                          id.part == (layer_part)part);
                    CHECK(layer_names_caster_matches(schemes[s], id.caster, casters[c]));
                    /* At most one dot above the channel in the default scheme. */
                    if (schemes[s] == LAYER_NAMES_COMPOSITOR)
                        CHECK(strchr(name, '.') == strrchr(name, '.'));
                }
    char b[LAYER_NAMES_MAX];
    CHECK(layer_names_format(LAYER_NAMES_COMPOSITOR, LAYER_SHADOW, "Glass.001", 0,
                             LAYER_PART_DIRECT, b, sizeof b) == SL_OK &&
          strcmp(b, "Shadow.Glass_001_Light0_Direct") == 0);
    CHECK(layer_names_format(LAYER_NAMES_PAPER, LAYER_SHADOW, "Glass.001", 0, LAYER_PART_DIRECT, b,
                             sizeof b) == SL_OK &&
          strcmp(b, "Shadow.Glass.001.Light0.Direct") == 0);
    CHECK(layer_names_format(LAYER_NAMES_COMPOSITOR, LAYER_SCATTERED, "Glass.001", -1,
                             LAYER_PART_ALL, b, sizeof b) == SL_OK &&
          strcmp(b, "Scattered.Glass_001") == 0);
    CHECK(layer_names_format(LAYER_NAMES_COMPOSITOR, LAYER_SHADOW, "G", 0, 0, b, 8) != SL_OK);
    CHECK(strcmp(layer_names_samples_channel(LAYER_NAMES_COMPOSITOR), "Samples.Y") == 0);
    CHECK(strcmp(layer_names_samples_channel(LAYER_NAMES_PAPER), "Samples") == 0);

    char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX];
    layer_id id;
    CHECK(layer_names_parse_channel("Shadow.Glass_Light1.G", LAYER_NAMES_ANY, &id, layer, comp) ==
              LAYER_SHADOW &&
          strcmp(layer, "Shadow.Glass_Light1") == 0 && strcmp(comp, "G") == 0 && id.light == 1);
    CHECK(layer_names_parse_channel("Shadow.Cube.001.Light0.R", LAYER_NAMES_ANY, &id, layer,
                                    comp) == LAYER_SHADOW &&
          strcmp(id.caster, "Cube.001") == 0 && id.light == 0);
    CHECK(layer_names_parse_channel("Samples", LAYER_NAMES_ANY, &id, layer, comp) == LAYER_SAMPLES);
    CHECK(layer_names_parse_channel("Samples.Y", LAYER_NAMES_ANY, &id, layer, comp) ==
          LAYER_SAMPLES);
    CHECK(layer_names_parse_channel("B", LAYER_NAMES_ANY, &id, layer, comp) == LAYER_IMAGE);
    CHECK(layer_names_parse_channel("Depth.Z", LAYER_NAMES_ANY, &id, layer, comp) == LAYER_OTHER);
    CHECK(layer_names_parse_channel("Shadow.R", LAYER_NAMES_ANY, &id, layer, comp) == LAYER_OTHER);
    layer_names_scheme sc;
    CHECK(layer_names_scheme_parse("paper", &sc) == SL_OK && sc == LAYER_NAMES_PAPER);
    CHECK(layer_names_scheme_parse("nested", &sc) != SL_OK);
    CHECK(layer_names_file_scheme(NULL) == LAYER_NAMES_PAPER);
    CHECK(layer_names_file_scheme("compositor") == LAYER_NAMES_COMPOSITOR);
}

/* ---- renders */

/* Every channel of the paper render has its counterpart, bit for bit. */
static void test_same_pixels(const exr_image *cn, const exr_image *pa)
{
    CHECK(cn->nchannels == pa->nchannels && cn->nchannels >= 3 + 3 * 14 + 1);
    size_t n = (size_t)cn->width * (size_t)cn->height;
    int matched = 0;
    for (int i = 0; i < pa->nchannels; i++) {
        char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX], want[2 * LAYER_NAMES_MAX];
        layer_id id;
        layer_kind k = layer_names_parse_channel(pa->names[i], LAYER_NAMES_PAPER, &id, layer, comp);
        CHECK(k != LAYER_OTHER);
        if (k == LAYER_IMAGE)
            snprintf(want, sizeof want, "%s", comp);
        else if (k == LAYER_SAMPLES)
            snprintf(want, sizeof want, "%s", layer_names_samples_channel(LAYER_NAMES_COMPOSITOR));
        else
            snprintf(want, sizeof want, "%s.%s", check_layer(k, id.caster, id.light, id.part),
                     comp);
        const float *q = exr_image_channel(cn, want);
        CHECK(q != NULL);
        if (q && memcmp(q, pa->data[i], n * sizeof *q) == 0)
            matched++;
        else
            printf("channel %s (%s) differs or is missing\n", pa->names[i], want);
    }
    CHECK(matched == pa->nchannels);
    CHECK(exr_image_channel(cn, "Shadow.Glass_001_Light1_Indirect.R") != NULL);
    CHECK(exr_image_channel(pa, "Shadow.Glass.001.Light1.Indirect.R") != NULL);
    const char *casters = exr_image_attr(cn, "shadowlayers.casters");
    CHECK(casters && strstr(casters, "Glass.001"));
    const char *scheme = exr_image_attr(cn, LAYER_NAMES_ATTR);
    CHECK(scheme && strcmp(scheme, "compositor") == 0);
}

static void test_nuke(const exr_image *cn, const exr_image *pa)
{
    /* The default scheme: every channel in a named layer (the image in
     * Nuke's main layer), every RGB layer's R, G, B as red, green, blue, no
     * two channels on one Nuke name. */
    int bad = 0;
    for (int i = 0; i < cn->nchannels; i++) {
        nuke_name m = nuke_map(cn->names[i]);
        char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX];
        layer_id id;
        layer_kind k =
            layer_names_parse_channel(cn->names[i], LAYER_NAMES_COMPOSITOR, &id, layer, comp);
        bool ok = k == LAYER_IMAGE ? m.layer[0] == '\0' : m.layer[0] != '\0';
        if (k == LAYER_SHADOW || k == LAYER_SCATTERED || k == LAYER_IMAGE)
            ok = ok && ((strcmp(comp, "R") == 0 && strcmp(m.chan, "red") == 0) ||
                        (strcmp(comp, "G") == 0 && strcmp(m.chan, "green") == 0) ||
                        (strcmp(comp, "B") == 0 && strcmp(m.chan, "blue") == 0));
        if (k == LAYER_SAMPLES)
            ok = ok && strcmp(m.layer, "Samples") == 0;
        for (int j = 0; j < i; j++) {
            nuke_name o = nuke_map(cn->names[j]);
            if (strcmp(o.layer, m.layer) == 0 && strcmp(o.chan, m.chan) == 0)
                ok = false;
        }
        if (!ok) {
            printf("nuke: %s -> %s.%s\n", cn->names[i], m.layer, m.chan);
            bad++;
        }
    }
    CHECK(bad == 0);
    /* The paper scheme is what the issue saw: split sub-layers are not colour
     * and Samples has no layer. */
    int not_colour = 0, layerless = 0;
    for (int i = 0; i < pa->nchannels; i++) {
        nuke_name m = nuke_map(pa->names[i]);
        if (strstr(pa->names[i], ".Light") && strcmp(m.chan, "red") != 0 &&
            strcmp(m.chan, "green") != 0 && strcmp(m.chan, "blue") != 0)
            not_colour++;
        if (strcmp(pa->names[i], "Samples") == 0 && m.layer[0] == '\0')
            layerless++;
    }
    CHECK(not_colour > 0 && layerless == 1);
}

/* composite reads both schemes, sub-layers by either spelling and casters
 * by their original name; the results are the same bits. */
static void test_composite_both(void)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd,
             "%s composite cn.exr -o c1.exr --strength Glass.001=0 --tint "
             "Ball_Light1_Direct=0.5,0.8,1 --strength Ball_Light0_Indirect=2",
             cc_binary);
    CHECK(cc_sh(cmd) == 0);
    snprintf(cmd, sizeof cmd,
             "%s composite pa.exr -o c2.exr --strength Glass.001=0 --tint "
             "Ball.Light1.Direct=0.5,0.8,1 --strength Shadow.Ball.Light0.Indirect=2",
             cc_binary);
    CHECK(cc_sh(cmd) == 0);
    snprintf(cmd, sizeof cmd,
             "%s composite cn.exr -o c3.exr --strength Glass_001=0 --tint "
             "Shadow.Ball.Light1.Direct=0.5,0.8,1 --strength Ball.Light0.Indirect=2",
             cc_binary);
    CHECK(cc_sh(cmd) == 0);
    exr_image a = {0}, b = {0}, c = {0};
    if (cc_read("c1.exr", &a) && cc_read("c2.exr", &b) && cc_read("c3.exr", &c)) {
        CHECK(cc_max_diff_rgb(&a, &b) == 0.0);
        CHECK(cc_max_diff_rgb(&a, &c) == 0.0);
    } else {
        CHECK(!"composite outputs");
    }
    exr_image_free(&a), exr_image_free(&b), exr_image_free(&c);
    /* view lists the casters of both. */
    snprintf(cmd, sizeof cmd,
             "%s view cn.exr -o v1.html && %s view pa.exr -o v2.html && grep -q Glass_001 "
             "v1.html && grep -q Glass.001 v2.html",
             cc_binary, cc_binary);
    CHECK(cc_sh(cmd) == 0);
    /* info --json says which caster and sub-layer a layer is. */
    snprintf(cmd, sizeof cmd,
             "%s info --json cn.exr > i.json && grep -q '\"caster\": \"Glass.001\", "
             "\"light\": 1, \"part\": \"direct\"' i.json",
             cc_binary);
    CHECK(cc_sh(cmd) == 0);
}

/* split: one file per layer, each channel bit for bit. */
static void test_split(const exr_image *src)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s split cn.exr parts --quiet", cc_binary);
    CHECK(cc_sh(cmd) == 0);
    size_t n = (size_t)src->width * (size_t)src->height;
    int checked = 0, layers = 0;
    static const char *const rgb[3] = {"R", "G", "B"};
    for (int i = 0; i < src->nchannels; i++) {
        char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX], file[2 * LAYER_NAMES_MAX];
        layer_id id;
        layer_kind k = layer_names_parse_channel(src->names[i], LAYER_NAMES_ANY, &id, layer, comp);
        bool samples = k == LAYER_SAMPLES;
        if (!samples && strcmp(comp, "R") != 0)
            continue; /* one visit per layer */
        layers++;
        snprintf(file, sizeof file, "parts/%s.exr", layer[0] ? layer : "image");
        exr_image part = {0};
        if (!cc_read(file, &part)) {
            CHECK(!"split file");
            continue;
        }
        bool ok = part.width == src->width && part.height == src->height;
        for (int c = 0; c < (samples ? 1 : 3) && ok; c++) {
            char full[2 * LAYER_NAMES_MAX];
            snprintf(full, sizeof full, "%s%s%s", layer, layer[0] ? "." : "",
                     samples ? "Y" : rgb[c]);
            const float *a = exr_image_channel(src, full);
            const float *b = exr_image_channel(&part, samples ? "Y" : rgb[c]);
            ok = a && b && memcmp(a, b, n * sizeof *a) == 0;
        }
        ok = ok && part.nchannels == (samples ? 1 : 3);
        const char *from = exr_image_attr(&part, "shadowlayers.layer");
        ok = ok && from && strcmp(from, layer) == 0;
        snprintf(file, sizeof file, "%s/parts/%s.png", cc_dir, layer[0] ? layer : "image");
        struct stat sb;
        ok = ok && stat(file, &sb) == 0;
        if (!ok)
            printf("split: layer \"%s\" differs\n", layer);
        checked += ok;
        exr_image_free(&part);
    }
    CHECK(layers == 1 + 14 + 2 + 1 && checked == layers);
    snprintf(cmd, sizeof cmd, "%s split missing.exr parts2 2>/dev/null", cc_binary);
    CHECK(cc_sh(cmd) == 1);
    snprintf(cmd, sizeof cmd, "%s split cn.exr 2>/dev/null", cc_binary);
    CHECK(cc_sh(cmd) == 2);
    snprintf(cmd, sizeof cmd, "%s render x.pbrt --channel-names nested 2>/dev/null", cc_binary);
    CHECK(cc_sh(cmd) == 2);
}

int main(void)
{
    test_nuke_rule_itself();
    test_round_trip();
    if (!cc_setup("names"))
        return check_done("test_layer_names") ? 1 : 77;
    exr_image cn = {0}, pa = {0};
    CHECK(cc_render("cn.exr", "compositor") && cc_render("pa.exr", "paper"));
    if (cc_read("cn.exr", &cn) && cc_read("pa.exr", &pa)) {
        test_same_pixels(&cn, &pa);
        test_nuke(&cn, &pa);
        test_composite_both();
        test_split(&cn);
    } else {
        CHECK(!"renders");
    }
    exr_image_free(&cn);
    exr_image_free(&pa);
    cc_cleanup(check_failures);
    return check_done("test_layer_names");
}
