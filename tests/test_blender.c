/* Blender 3.4 (Debian's blender, installed by `make deps-compositors`) reads
 * a render with casters and every split in batch mode: the layers and
 * passes it reports keep each caster's sub-layers as passes of one layer and
 * keep Samples (the paper scheme, for contrast, scatters them); the node tree
 * of tools/blender/shadow_layers.py, rendered headless, equals `composite`
 * for the same strengths and tints, and its ratio equals `composite --ratio`
 * (max abs difference under 1e-6). Skips (77) only when blender is absent. */
#include "check.h"
#include "check_compositors.h"
#include "layers/layer_names.h"

#define MAX_PASSES 256

typedef struct pass {
    char layer[LAYER_NAMES_MAX], name[LAYER_NAMES_MAX];
} pass;

/* Runs the script on exr with extra options; reads the LAYER lines of --list
 * into passes (when given). */
static bool run_script(const char *exr, const char *opts, pass *passes, int *npasses)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd,
             "blender -b --factory-startup --python %s/tools/blender/shadow_layers.py -- %s "
             "--list %s > blender_%s.log 2>&1",
             cc_source, exr, opts, exr);
    if (cc_sh(cmd) != 0) {
        printf("blender failed; see %s/blender_%s.log\n", cc_dir, exr);
        return false;
    }
    char log[1024];
    snprintf(log, sizeof log, "blender_%s.log", exr);
    FILE *f = fopen(cc_path(log), "rb");
    if (!f)
        return false;
    char line[2048];
    int n = 0;
    while (fgets(line, sizeof line, f))
        if (strncmp(line, "LAYER\t", 6) == 0 && passes && n < MAX_PASSES) {
            char *a = line + 6, *b = strchr(a, '\t'), *c = b ? strchr(b + 1, '\t') : NULL;
            if (!b || !c)
                continue;
            *b = *c = '\0';
            if (strlen(a) >= LAYER_NAMES_MAX || strlen(b + 1) >= LAYER_NAMES_MAX)
                continue;
            memcpy(passes[n].layer, a, strlen(a) + 1);
            memcpy(passes[n].name, b + 1, strlen(b + 1) + 1);
            n++;
        }
    fclose(f);
    if (npasses)
        *npasses = n;
    return true;
}

static int find_pass(const pass *p, int n, const char *layer, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(p[i].layer, layer) == 0 && strcmp(p[i].name, name) == 0)
            return i;
    return -1;
}

/* How many Blender layers hold the shadow sub-layers of caster cn. */
static int layers_of_caster(const exr_image *img, layer_names_scheme s, const pass *p, int n,
                            const char *cn, int *found)
{
    char seen[16][LAYER_NAMES_MAX];
    int nseen = 0;
    *found = 0;
    for (int i = 0; i < img->nchannels; i++) {
        char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX];
        layer_id id;
        if (layer_names_parse_channel(img->names[i], s, &id, layer, comp) != LAYER_SHADOW ||
            strcmp(comp, "R") != 0 || strcmp(id.caster, cn) != 0)
            continue;
        /* Blender's split: the channel's last token, then the pass, then the layer. */
        const char *dot = strrchr(layer, '.');
        char blayer[LAYER_NAMES_MAX];
        snprintf(blayer, sizeof blayer, "%.*s", (int)(dot - layer), layer);
        int k = find_pass(p, n, blayer, dot + 1);
        if (k < 0)
            continue;
        (*found)++;
        int j = 0;
        while (j < nseen && strcmp(seen[j], blayer) != 0)
            j++;
        if (j == nseen && nseen < 16)
            snprintf(seen[nseen++], LAYER_NAMES_MAX, "%s", blayer);
    }
    return nseen;
}

int main(void)
{
    if (!cc_have("blender")) {
        printf("blender is not installed (make deps-compositors); skipped\n");
        return 77;
    }
    if (!cc_setup("blender"))
        return 77;
    CHECK(cc_render("cn.exr", "compositor") && cc_render("pa.exr", "paper"));
    exr_image cn = {0}, pa = {0};
    if (!cc_read("cn.exr", &cn) || !cc_read("pa.exr", &pa)) {
        CHECK(!"renders");
        return check_done("test_blender");
    }

    /* The layers and passes Blender reports. */
    static pass p[MAX_PASSES];
    int n = 0;
    CHECK(run_script("cn.exr", "--save cn.blend", p, &n));
    printf("blender reports %d passes\n", n);
    CHECK(find_pass(p, n, "", "Combined") >= 0);
    CHECK(find_pass(p, n, "", "Samples") >= 0);
    static const char *const casters[2] = {"Glass_001", "Ball"};
    for (int c = 0; c < 2; c++) {
        int found = 0;
        int nl = layers_of_caster(&cn, LAYER_NAMES_COMPOSITOR, p, n, casters[c], &found);
        printf("%s: %d sub-layers found as passes of %d Blender layers\n", casters[c], found, nl);
        CHECK(nl == 1 && found == 7); /* S, and Light0/1 with Direct and Indirect */
        CHECK(find_pass(p, n, "Scattered", casters[c]) >= 0);
    }
    struct stat sb;
    CHECK(stat(cc_path("cn.blend"), &sb) == 0 && sb.st_size > 0);

    /* The paper scheme, read by the same Blender: one caster's sub-layers
     * land in several layers and Samples is dropped (what the issue saw). */
    static pass q[MAX_PASSES];
    int m = 0;
    if (!getenv("SL_TEST_QUICK")) { /* one Blender run less under the sanitizers */
        CHECK(run_script("pa.exr", "--save pa.blend", q, &m));
        int found = 0;
        CHECK(layers_of_caster(&pa, LAYER_NAMES_PAPER, q, m, "Ball", &found) > 1);
        CHECK(find_pass(q, m, "", "Samples") < 0);
    }

    /* The node tree rendered headless equals composite. */
    const char *edits = "--strength Glass.001=0 --tint Ball_Light1_Direct=0.5,0.8,1 "
                        "--strength Ball_Light0_Indirect=2 --tint Ball_Light0_Indirect=1,0.4,0.2";
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "%s composite cn.exr -o comp.exr %s", cc_binary, edits);
    CHECK(cc_sh(cmd) == 0);
    /* The script takes the same names (Glass.001 or Glass_001). */
    snprintf(cmd, sizeof cmd, "%s --render blender.exr", edits);
    CHECK(run_script("cn.exr", cmd, NULL, NULL));
    exr_image a = {0}, b = {0};
    if (cc_read("comp.exr", &a) && cc_read("blender.exr", &b)) {
        double d = cc_max_diff_rgb(&a, &b);
        printf("blender composite vs shadowlayers composite: max abs difference %.3g\n", d);
        CHECK(d < 1e-6);
    } else {
        CHECK(!"composite outputs");
    }
    exr_image_free(&a), exr_image_free(&b);
    /* Not vacuous: the edits change the image. */
    exr_image img = {0};
    if (cc_read("cn.exr", &img) && cc_read("comp.exr", &a))
        CHECK(cc_max_diff_rgb(&img, &a) > 1e-3);
    exr_image_free(&img), exr_image_free(&a);

    /* The ratio matte of a tinted edit equals composite --ratio (one Blender
     * run less under the sanitizers: the release run checks it). */
    if (!getenv("SL_TEST_QUICK")) {
        snprintf(cmd, sizeof cmd,
                 "%s composite cn.exr --ratio Ball_Light0_Direct -o ratio.exr --strength "
                 "Ball_Light0_Direct=0.5 --tint Ball_Light0_Direct=0.2,0.4,1",
                 cc_binary);
        CHECK(cc_sh(cmd) == 0);
        CHECK(run_script("cn.exr",
                         "--ratio Ball_Light0_Direct --strength Ball_Light0_Direct=0.5 --tint "
                         "Ball_Light0_Direct=0.2,0.4,1 --render bratio.exr",
                         NULL, NULL));
        if (cc_read("ratio.exr", &a) && cc_read("bratio.exr", &b)) {
            double d = cc_max_diff_rgb(&a, &b);
            printf("blender ratio vs composite --ratio: max abs difference %.3g\n", d);
            CHECK(d < 1e-6);
        } else {
            CHECK(!"ratio outputs");
        }
        exr_image_free(&a), exr_image_free(&b);
    }
    exr_image_free(&cn), exr_image_free(&pa);
    cc_cleanup(check_failures);
    return check_done("test_blender");
}
