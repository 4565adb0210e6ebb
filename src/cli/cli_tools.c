/* cli_tools: the flags of info, composite and view. */
#include "cli/cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "tools/composite.h"
#include "io/exr.h"
#include "tools/info.h"
#include "io/pngio.h"
#include "tools/split.h"
#include "tools/view.h"

static const char cli_info_usage[] =
    "usage: shadowlayers info FILE.exr [--json] [--contact-sheet SHEET.png]\n"
    "                         [--exposure EV] [--thumb N]\n"
    "\n"
    "Prints the image size, every layer with its channels and their mean and max\n"
    "(over finite values; non-finite ones are counted), and the render settings\n"
    "stored in the header (attributes shadowlayers.*).\n"
    "\n"
    "  --json                 the same as one JSON object: {file, width, height,\n"
    "                         layers: [{name, kind, [caster, light, part,] channels:\n"
    "                         [{name, channel, mean, max, nonfinite}]}], settings:\n"
    "                         {name: value}}; kind: image, shadow, scattered,\n"
    "                         samples or other; caster: the scene's name; light:\n"
    "                         null for all; part: all, direct or indirect\n"
    "  --contact-sheet FILE   also write a PNG with every layer shrunk to a thumbnail\n"
    "                         and its name under it (the image is \"(image)\")\n"
    "  --exposure EV          scale the thumbnails by 2^EV (default 0)\n"
    "  --thumb N              largest thumbnail side in pixels (default 256)\n"
    "  -h, --help             this text\n";

static const char cli_composite_usage[] =
    "usage: shadowlayers composite FILE.exr -o OUT.exr|OUT.png [edits] [--exposure EV]\n"
    "       shadowlayers composite FILE.exr --ratio LAYER -o RATIO.exr|RATIO.png [edits]\n"
    "\n"
    "Edits the shadows of a render with shadow layers, without rendering again.\n"
    "LAYER is a caster (Glass), or one of its sub-layers when the file has them\n"
    "(Glass_Light0, Glass_Light0_Direct, Glass_Indirect); \"Shadow.Glass\", the paper's\n"
    "names (Glass.Light0.Direct) and a caster's scene name (Glass.001 for the\n"
    "channels' Glass_001) work too.\n"
    "\n"
    "Edits (repeat them for other layers; a later value replaces an earlier one):\n"
    "  --strength LAYER=K     shadow strength: 1 keeps it, 0 removes it, 2 doubles it\n"
    "  --tint LAYER=R,G,B     multiplies the strength per channel (the shadow's colour\n"
    "                         grading: 1,0.8,0.6 keeps its red and weakens its blue);\n"
    "                         also LAYER=#rrggbb (components / 255) or LAYER=V (grey)\n"
    "  --blur LAYER=SIGMA     blurs the shadow ratio: Gaussian, SIGMA pixels\n"
    "                         (0 to 256), 3 SIGMA either side, edges clamped\n"
    "  --offset LAYER=DX,DY   moves the shadow ratio DX pixels right and DY down\n"
    "                         (bilinear for fractions, edges clamped)\n"
    "  --matte LAYER=FILE     a grey matte (PNG: grey or the mean of R, G, B, as stored\n"
    "                         / max code; EXR: channel Y, else R), the image's size:\n"
    "                         1 keeps the shadow, 0 removes it\n"
    "\n"
    "Output:\n"
    "  -o, --output FILE      .exr: the image as float R, G, B with the source's\n"
    "                         shadowlayers.* settings and shadowlayers.composite;\n"
    "                         .png: the sRGB preview (2^EV, clamped, sRGB curve)\n"
    "  --exposure EV          PNG previews only (default 0)\n"
    "  --ratio LAYER          write LAYER's shadow ratio after its edits instead\n"
    "                         (I / (I + S) when it has none)\n"
    "\n"
    "The maths, per channel, I the image, P an edited layer, k t its strength times\n"
    "tint, m its matte (1 without one):\n"
    "  U  = I + P                 the image without P's shadow\n"
    "  r  = I / U (1 where U = 0) the shadow ratio\n"
    "  r' = 1 - m (1 - offset(blur(r)))   blur, then offset, then matte\n"
    "  P' = U (1 - r')            the reshaped shadow; m P without blur or offset\n"
    "  D  = P - k t P'            the light the edit gives back\n"
    "  O  = I + (D_1 + D_2 + ...) edits summed in the file's (sorted) layer order\n"
    "So one edit gives O = (I + S)(1 - k t (1 - r')), and without reshaping\n"
    "O = I + (1 - k t) S. Strength 1, tint 1 and no reshaping return I exactly;\n"
    "strength 0 returns I + S. Edits may not overlap (a caster and its own\n"
    "sub-layers); layers without edits keep their shadows. The ratio written by\n"
    "--ratio is O_P / U = 1 - k t (1 - r'). `shadowlayers view` computes the same.\n"
    "\n"
    "  -h, --help             this text\n";

static const char cli_view_usage[] =
    "usage: shadowlayers view FILE.exr -o PAGE.html\n"
    "\n"
    "Writes one self-contained HTML page (no network; the layers are embedded as\n"
    "float32) that recomposites the image live in the browser: an exposure slider\n"
    "and, per caster, an on/off toggle, a strength slider (0 to 3) and a tint\n"
    "picker. It computes what `shadowlayers composite` writes to a PNG for the same\n"
    "settings (--exposure, --strength C=k, 0 when off, --tint C=#rrggbb) and shows\n"
    "that command. Sub-layers, blur, offset and mattes are composite-only.\n"
    "\n"
    "  -o, --output FILE      the page\n"
    "  -h, --help             this text\n";

static int usage_error(const char *cmd, const char *fmt, const char *arg)
{
    fputs("shadowlayers: ", stderr);
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n(try shadowlayers %s --help)\n", cmd);
    return 2;
}

static bool parse_float(const char *s, float *out)
{
    char *end;
    errno = 0;
    float v = strtof(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return false;
    *out = v;
    return true;
}

/* "a,b,c" into up to n floats; returns how many, or -1. */
static int parse_floats(const char *s, float *out, int n)
{
    int k = 0;
    while (k < n) {
        char *end;
        errno = 0;
        float v = strtof(s, &end);
        if (errno || end == s || !isfinite(v))
            return -1;
        out[k++] = v;
        if (*end == '\0')
            return k;
        if (*end != ',')
            return -1;
        s = end + 1;
    }
    return -1;
}

static bool has_ext(const char *path, const char *ext)
{
    size_t a = strlen(path), b = strlen(ext);
    return a > b && strcasecmp(path + a - b, ext) == 0;
}

/* ------------------------------------------------------------ info */

int cli_info(int argc, char **argv)
{
    const char *in = NULL, *sheet = NULL;
    bool json = false;
    float exposure = 0.0f;
    int thumb = 256;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        bool takes = strcmp(a, "--contact-sheet") == 0 || strcmp(a, "--exposure") == 0 ||
                     strcmp(a, "--thumb") == 0;
        if (takes && !v)
            return usage_error("info", "%s needs a value", a);
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(cli_info_usage, stdout);
            return 0;
        } else if (strcmp(a, "--json") == 0) {
            json = true;
        } else if (strcmp(a, "--contact-sheet") == 0) {
            sheet = argv[++i];
        } else if (strcmp(a, "--exposure") == 0) {
            if (!parse_float(argv[++i], &exposure))
                return usage_error("info", "--exposure takes a number, not \"%s\"", v);
        } else if (strcmp(a, "--thumb") == 0) {
            float t;
            if (!parse_float(argv[++i], &t) || t != floorf(t) || t < 8 || t > 4096)
                return usage_error("info", "--thumb takes an integer from 8 to 4096, not \"%s\"",
                                   v);
            thumb = (int)t;
        } else if (a[0] == '-' && a[1]) {
            return usage_error("info", "unknown option \"%s\"", a);
        } else if (!in) {
            in = a;
        } else {
            return usage_error("info", "more than one input given (\"%s\")", a);
        }
    }
    if (!in)
        return usage_error("info", "%s", "info needs an EXR file");
    exr_image img = {0};
    if (exr_read(in, &img) != SL_OK)
        return 1;
    info_print(stdout, &img, in, json);
    int rc = 0;
    if (sheet && info_contact_sheet(&img, sheet, exposure, thumb) != SL_OK)
        rc = 1;
    exr_image_free(&img);
    return rc;
}

/* ------------------------------------------------------------ composite */

typedef struct edit_list {
    composite_edit *e;
    const char **matte_path;
    int n;
} edit_list;

/* The edit for layer name (new when absent); NULL when out of memory. */
static int edit_for(edit_list *l, const char *name, size_t len)
{
    for (int i = 0; i < l->n; i++)
        if (strlen(l->e[i].layer) == len && strncmp(l->e[i].layer, name, len) == 0)
            return i;
    char *copy = malloc(len + 1);
    composite_edit *e = realloc(l->e, ((size_t)l->n + 1) * sizeof *e);
    if (e)
        l->e = e;
    const char **m = realloc(l->matte_path, ((size_t)l->n + 1) * sizeof *m);
    if (m)
        l->matte_path = m;
    if (!copy || !e || !m) {
        free(copy);
        return -1;
    }
    memcpy(copy, name, len);
    copy[len] = '\0';
    l->e[l->n] = composite_edit_default(copy);
    l->matte_path[l->n] = NULL;
    return l->n++;
}

static void free_edits(edit_list *l)
{
    for (int i = 0; i < l->n; i++) {
        free((char *)l->e[i].layer);
        free((float *)l->e[i].matte);
    }
    free(l->e);
    free(l->matte_path);
}

static bool parse_tint(const char *v, float t[3])
{
    if (v[0] == '#') {
        if (strlen(v) != 7 || strspn(v + 1, "0123456789abcdefABCDEF") != 6)
            return false;
        for (int c = 0; c < 3; c++) {
            char hex[3] = {v[1 + 2 * c], v[2 + 2 * c], 0};
            t[c] = (float)strtol(hex, NULL, 16) / 255.0f;
        }
        return true;
    }
    int n = parse_floats(v, t, 3);
    if (n == 1)
        t[1] = t[2] = t[0];
    return n == 1 || n == 3;
}

/* One "--flag LAYER=VALUE"; returns 0 or the usage status. */
static int parse_edit(edit_list *l, const char *flag, const char *arg)
{
    const char *eq = strrchr(arg, '=');
    if (!eq || eq == arg || !eq[1])
        return usage_error("composite", "edits are LAYER=VALUE, not \"%s\"", arg);
    int i = edit_for(l, arg, (size_t)(eq - arg));
    if (i < 0) {
        error_msg("out of memory");
        return 1;
    }
    composite_edit *e = &l->e[i];
    const char *v = eq + 1;
    if (strcmp(flag, "--strength") == 0) {
        if (!parse_float(v, &e->strength))
            return usage_error("composite", "--strength takes LAYER=K, not \"%s\"", arg);
    } else if (strcmp(flag, "--tint") == 0) {
        if (!parse_tint(v, e->tint))
            return usage_error("composite", "--tint takes LAYER=R,G,B or LAYER=#rrggbb, not \"%s\"",
                               arg);
    } else if (strcmp(flag, "--blur") == 0) {
        if (!parse_float(v, &e->blur) || !(e->blur >= 0.0f && e->blur <= COMPOSITE_MAX_BLUR))
            return usage_error("composite",
                               "--blur takes LAYER=SIGMA with SIGMA in [0, 256], "
                               "not \"%s\"",
                               arg);
    } else if (strcmp(flag, "--offset") == 0) {
        if (parse_floats(v, e->offset, 2) != 2)
            return usage_error("composite", "--offset takes LAYER=DX,DY, not \"%s\"", arg);
    } else {
        l->matte_path[i] = v;
    }
    return 0;
}

static int write_rgb(const char *path, const exr_image *img, const float *rgb, float exposure,
                     const char *history)
{
    if (has_ext(path, ".png"))
        return pngio_write_preview(path, img->width, img->height, rgb, exposure) == SL_OK ? 0 : 1;
    exr_attr *attrs = calloc((size_t)img->nattrs + 2, sizeof *attrs);
    if (!attrs) {
        error_msg("out of memory");
        return 1;
    }
    int na = 0;
    for (int i = 0; i < img->nattrs; i++)
        if (strncmp(img->attr_names[i], "shadowlayers.", 13) == 0 &&
            strcmp(img->attr_names[i], "shadowlayers.composite") != 0)
            attrs[na++] =
                (exr_attr){img->attr_names[i], EXR_ATTR_STRING, img->attr_values[i], 0, 0};
    attrs[na++] = (exr_attr){"shadowlayers.composite", EXR_ATTR_STRING, history, 0, 0};
    exr_layer layer = {"", 3, rgb};
    sl_status st = exr_write(path, img->width, img->height, &layer, 1, attrs, na);
    free(attrs);
    return st == SL_OK ? 0 : 1;
}

int cli_composite(int argc, char **argv)
{
    const char *in = NULL, *out = NULL, *ratio = NULL;
    float exposure = 0.0f;
    edit_list edits = {0};
    char history[4096] = "";
    size_t hlen = 0;
    int rc = 0;
    for (int i = 0; i < argc && rc == 0; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        bool is_edit = strcmp(a, "--strength") == 0 || strcmp(a, "--tint") == 0 ||
                       strcmp(a, "--blur") == 0 || strcmp(a, "--offset") == 0 ||
                       strcmp(a, "--matte") == 0;
        bool takes = is_edit || strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0 ||
                     strcmp(a, "--exposure") == 0 || strcmp(a, "--ratio") == 0;
        if (takes && !v) {
            rc = usage_error("composite", "%s needs a value", a);
        } else if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(cli_composite_usage, stdout);
            free_edits(&edits);
            return 0;
        } else if (is_edit) {
            rc = parse_edit(&edits, a, v);
            if (hlen < sizeof history - 1) {
                int w = snprintf(history + hlen, sizeof history - hlen, "%s%s %s", hlen ? " " : "",
                                 a, v);
                hlen += w > 0 ? (size_t)w : 0;
            }
            i++;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            out = argv[++i];
        } else if (strcmp(a, "--ratio") == 0) {
            ratio = argv[++i];
        } else if (strcmp(a, "--exposure") == 0) {
            if (!parse_float(argv[++i], &exposure))
                rc = usage_error("composite", "--exposure takes a number, not \"%s\"", v);
        } else if (a[0] == '-' && a[1]) {
            rc = usage_error("composite", "unknown option \"%s\"", a);
        } else if (!in) {
            in = a;
        } else {
            rc = usage_error("composite", "more than one input given (\"%s\")", a);
        }
    }
    if (rc == 0 && !in)
        rc = usage_error("composite", "%s", "composite needs an EXR file");
    if (rc == 0 && !out)
        rc = usage_error("composite", "%s", "composite needs -o OUT.exr or -o OUT.png");
    if (rc == 0 && !has_ext(out, ".exr") && !has_ext(out, ".png"))
        rc = usage_error("composite", "the output must end in .exr or .png, not \"%s\"", out);
    if (rc != 0) {
        free_edits(&edits);
        return rc;
    }

    exr_image img = {0};
    composite_source src = {0};
    float *rgb = NULL;
    if (exr_read(in, &img) != SL_OK || composite_source_init(&src, &img, in) != SL_OK)
        rc = 1;
    for (int i = 0; i < edits.n && rc == 0; i++) {
        if (composite_find_layer(&src, edits.e[i].layer) < 0) {
            composite_unknown_layer(&src, edits.e[i].layer);
            rc = 1;
        } else if (edits.matte_path[i]) {
            float *m;
            if (composite_load_matte(edits.matte_path[i], src.width, src.height, &m) != SL_OK)
                rc = 1;
            else
                edits.e[i].matte = m;
        }
    }
    if (rc == 0) {
        rgb = malloc((size_t)src.width * (size_t)src.height * 3 * sizeof *rgb);
        if (!rgb) {
            error_msg("out of memory");
            rc = 1;
        }
    }
    if (rc == 0 && ratio) {
        composite_edit none = composite_edit_default(ratio);
        const composite_edit *e = &none;
        int li = composite_find_layer(&src, ratio);
        for (int i = 0; i < edits.n; i++)
            if (li >= 0 && composite_find_layer(&src, edits.e[i].layer) == li)
                e = &edits.e[i];
        rc = composite_ratio(&src, e, rgb) == SL_OK ? 0 : 1;
        if (rc == 0) {
            char h[4200];
            snprintf(h, sizeof h, "ratio %s%s%s", ratio, hlen ? "; " : "", history);
            rc = write_rgb(out, &img, rgb, exposure, h);
        }
    } else if (rc == 0) {
        rc = composite_apply(&src, edits.e, edits.n, rgb) == SL_OK ? 0 : 1;
        if (rc == 0)
            rc = write_rgb(out, &img, rgb, exposure, history);
    }
    free(rgb);
    composite_source_free(&src);
    exr_image_free(&img);
    free_edits(&edits);
    return rc;
}

/* ------------------------------------------------------------ view */

int cli_view(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(cli_view_usage, stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (i + 1 >= argc)
                return usage_error("view", "%s needs a value", a);
            out = argv[++i];
        } else if (a[0] == '-' && a[1]) {
            return usage_error("view", "unknown option \"%s\"", a);
        } else if (!in) {
            in = a;
        } else {
            return usage_error("view", "more than one input given (\"%s\")", a);
        }
    }
    if (!in)
        return usage_error("view", "%s", "view needs an EXR file");
    if (!out)
        return usage_error("view", "%s", "view needs -o PAGE.html");
    exr_image img = {0};
    composite_source src = {0};
    int rc = 0;
    if (exr_read(in, &img) != SL_OK || composite_source_init(&src, &img, in) != SL_OK ||
        view_write_page(&src, in, out) != SL_OK)
        rc = 1;
    composite_source_free(&src);
    exr_image_free(&img);
    return rc;
}

/* ------------------------------------------------------------ split */

static const char cli_split_usage[] =
    "usage: shadowlayers split FILE.exr DIR/ [--no-preview] [--exposure EV] [--quiet]\n"
    "\n"
    "Writes each layer of FILE.exr as its own EXR in DIR (created if missing), for\n"
    "tools that read one layer per file (GIMP, Krita, image viewers): the image as\n"
    "DIR/image.exr, Shadow.Glass as DIR/Shadow.Glass.exr with channels R, G, B (the\n"
    "values bit for bit), Samples as one channel Y; each with a PNG preview.\n"
    "\n"
    "  --no-preview           no PNG previews\n"
    "  --exposure EV          previews scaled by 2^EV (default 0)\n"
    "  --quiet                do not list the files written\n"
    "  -h, --help             this text\n";

int cli_split(int argc, char **argv)
{
    const char *in = NULL, *dir = NULL;
    bool previews = true, quiet = false;
    float exposure = 0.0f;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(cli_split_usage, stdout);
            return 0;
        } else if (strcmp(a, "--no-preview") == 0) {
            previews = false;
        } else if (strcmp(a, "--quiet") == 0) {
            quiet = true;
        } else if (strcmp(a, "--exposure") == 0) {
            if (i + 1 >= argc || !parse_float(argv[i + 1], &exposure))
                return usage_error("split", "--exposure takes a number, not \"%s\"",
                                   i + 1 < argc ? argv[i + 1] : "");
            i++;
        } else if (a[0] == '-' && a[1]) {
            return usage_error("split", "unknown option \"%s\"", a);
        } else if (!in) {
            in = a;
        } else if (!dir) {
            dir = a;
        } else {
            return usage_error("split", "more than two arguments given (\"%s\")", a);
        }
    }
    if (!in || !dir)
        return usage_error("split", "%s", "split needs FILE.exr and DIR");
    exr_image img = {0};
    int rc = 0;
    if (exr_read(in, &img) != SL_OK ||
        split_write(&img, in, dir, exposure, previews, quiet) != SL_OK)
        rc = 1;
    exr_image_free(&img);
    return rc;
}
