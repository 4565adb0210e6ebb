/* cli_render: the render command's flags. */
#include "cli/cli.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "layers/layer_names.h"
#include "load/builder.h"
#include "render/render.h"
#include "render/stats.h"

const char cli_render_usage[] =
    "usage: shadowlayers render SCENE.pbrt [options]\n"
    "\n"
    "Renders a pbrt-v3 scene with a path tracer and writes an OpenEXR file with the\n"
    "image and, for every shadow caster, its global-illumination shadow layer, plus\n"
    "PNG previews beside it.\n"
    "\n"
    "Options (they override the scene file):\n"
    "  -o, --output FILE.exr  output file (default: the Film's filename with .exr)\n"
    "  --spp N                samples per pixel\n"
    "  --seed N               random seed (default 0); same seed, spp and size give\n"
    "                         the same image whatever the thread count\n"
    "  --threads N            rendering threads (default: all cores)\n"
    "  --width W --height H   resolution (keeps the camera's field of view; given one,\n"
    "                         the other follows the film's aspect ratio)\n"
    "  --quiet                no progress bar or summary\n"
    "  --no-preview           do not write PNG previews\n"
    "\n"
    "Shadow layers (Integrator \"shadow\" in the scene sets the same):\n"
    "  --casters LIST         casters: object names, comma-separated; a group is\n"
    "                         NAME=OBJ1+OBJ2 (e.g. \"Boxes=TallBox+ShortBox,Glass\")\n"
    "  --catchers LIST        objects that catch shadows (default: every surface)\n"
    "  --noselfshadow LIST    casters whose own shadow stays in the image (\"*\": all)\n"
    "  --skip-prob P          probability of passing a caster, in [0,1] (default 0.5)\n"
    "  --skip-mode MODE       random: pass or scatter at random with --skip-prob (default);\n"
    "                         both: follow both, no random choice (less noise, more rays)\n"
    "  --max-skips N          compatibility limit on skip decisions per path\n"
    "  --split-lights         also one layer per caster and light: Shadow.C_Light<i>\n"
    "  --split-direct         also direct and indirect parts: Shadow.C[_Light<i>]_Direct\n"
    "                         and _Indirect\n"
    "  --scattered            also each caster's scattered layer Scattered.C = I - B_C\n"
    "  --channel-names NAMES  compositor (default): channels Shadow.C_Light0_Direct.R,\n"
    "                         Samples.Y, dots in caster names become _, as Blender, Nuke\n"
    "                         and OpenImageIO show layers; paper: the paper's nested\n"
    "                         Shadow.C.Light0.Direct.R and a bare Samples channel\n"
    "  --plain                an ordinary render: no layer bookkeeping at all\n"
    "  --reference invisible:NAME | blackbody:NAME\n"
    "                         the altered render T or B of caster NAME (main layer only)\n"
    "\n"
    "Long renders:\n"
    "  --time SECONDS         render whole passes until the time is spent (with --spp:\n"
    "                         at most that many); the last pass may finish late\n"
    "  --target-noise V       adaptive: stop each pixel when the relative standard error\n"
    "                         of its image, and of each shadow layer it reaches (relative\n"
    "                         to the unshadowed value I+S), is under V; the EXR gets a\n"
    "                         per-pixel Samples channel\n"
    "  --min-spp N --max-spp M  adaptive bounds (default 16, and --spp or 1024)\n"
    "  --checkpoint FILE      keep the render's state in FILE (replaced atomically)\n"
    "  --checkpoint-every S   seconds between checkpoints (default 60; 0: every pass)\n"
    "  --resume FILE          continue from a checkpoint of the same scene and settings\n"
    "                         (then checkpoints go to FILE unless --checkpoint is given);\n"
    "                         the result equals an uninterrupted render bit for bit\n"
    "  --stats FILE.json      time, samples, rays, rates, path lengths, light connections\n"
    "                         that reach no layer, dropped samples, per-layer means\n"
    "  SIGINT or SIGTERM finishes the samples in flight, writes the image reached so\n"
    "  far (and the checkpoint) and exits with 130 or 143; a second signal stops at once.\n"
    "\n"
    "Render farms (then the EXR is partial: join the parts with shadowlayers merge):\n"
    "  --part I/N             only the I-th of N parts of the tiles (dealt so that parts\n"
    "                         cost about the same)\n"
    "  --sample-range A:B     only sample indices A..B-1 of every pixel (B at most the\n"
    "                         sampler's spp; not with --target-noise)\n"
    "\n"
    "  -h, --help             this text\n";

int cli_usage_error(const char *fmt, const char *arg)
{
    fputs("shadowlayers: ", stderr);
    fprintf(stderr, fmt, arg);
    fputs("\nusage: shadowlayers render SCENE.pbrt [-o OUT.exr] [--spp N] [--seed N] [--threads N] "
          "[--width W --height H] [--quiet] ...\n(try shadowlayers --help)\n",
          stderr);
    return 2;
}

static bool parse_int(const char *s, long long lo, long long hi, long long *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        return false;
    *out = v;
    return true;
}

static bool parse_float(const char *s, float *out)
{
    char *end;
    errno = 0;
    float v = strtof(s, &end);
    if (errno || end == s || *end)
        return false;
    *out = v;
    return true;
}

static bool parse_seconds(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !(v >= 0 && v < 1e9))
        return false;
    *out = v;
    return true;
}

/* The first SIGINT or SIGTERM asks the render to stop; the handler is reset
 * (SA_RESETHAND), so a second one ends the process at once. */
static volatile sig_atomic_t stop_signal;

static void on_signal(int sig)
{
    stop_signal = sig;
}

static void catch_signals(bool on)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on ? on_signal : SIG_DFL;
    sa.sa_flags = on ? SA_RESETHAND : 0;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

int cli_render(int argc, char **argv)
{
    const char *stats_path = NULL;
    render_options o = render_options_default();
    const char *scene_path = NULL;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        long long n;
#define NEED_VALUE()                                                                               \
    do {                                                                                           \
        if (!v)                                                                                    \
            return cli_usage_error("%s needs a value", a);                                         \
        i++;                                                                                       \
    } while (0)
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(cli_render_usage, stdout);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            NEED_VALUE();
            o.output = v;
        } else if (strcmp(a, "--spp") == 0) {
            NEED_VALUE();
            if (!parse_int(v, 1, 1 << 24, &n))
                return cli_usage_error("--spp takes a positive integer, not \"%s\"", v);
            o.spp = (int)n;
        } else if (strcmp(a, "--seed") == 0) {
            NEED_VALUE();
            if (!parse_int(v, 0, 2147483647LL, &n))
                return cli_usage_error("--seed takes an integer from 0 to 2147483647, not \"%s\"",
                                       v);
            o.seed = (unsigned long long)n;
        } else if (strcmp(a, "--threads") == 0) {
            NEED_VALUE();
            if (!parse_int(v, 1, 1024, &n))
                return cli_usage_error("--threads takes an integer from 1 to 1024, not \"%s\"", v);
            o.threads = (int)n;
        } else if (strcmp(a, "--width") == 0 || strcmp(a, "--height") == 0) {
            NEED_VALUE();
            if (!parse_int(v, 1, 65536, &n))
                return cli_usage_error("resolution takes an integer from 1 to 65536, not \"%s\"",
                                       v);
            if (a[2] == 'w')
                o.width = (int)n;
            else
                o.height = (int)n;
        } else if (strcmp(a, "--quiet") == 0) {
            o.quiet = true;
        } else if (strcmp(a, "--no-preview") == 0) {
            o.previews = false;
        } else if (strcmp(a, "--casters") == 0) {
            NEED_VALUE();
            o.shadow.casters = v;
        } else if (strcmp(a, "--catchers") == 0) {
            NEED_VALUE();
            o.shadow.catchers = v;
        } else if (strcmp(a, "--noselfshadow") == 0) {
            NEED_VALUE();
            o.shadow.noselfshadow = v;
        } else if (strcmp(a, "--skip-prob") == 0) {
            NEED_VALUE();
            float p;
            if (!parse_float(v, &p) || !(p >= 0 && p <= 1))
                return cli_usage_error("--skip-prob takes a number in [0, 1], not \"%s\"", v);
            o.shadow.skip_prob = p;
        } else if (strcmp(a, "--skip-mode") == 0) {
            NEED_VALUE();
            if (strcmp(v, "random") != 0 && strcmp(v, "both") != 0)
                return cli_usage_error("--skip-mode takes random or both, not \"%s\"", v);
            o.shadow.skip_mode = v;
        } else if (strcmp(a, "--max-skips") == 0) {
            NEED_VALUE();
            if (!parse_int(v, 0, 1 << 20, &n))
                return cli_usage_error("--max-skips takes a non-negative integer, not \"%s\"", v);
            o.shadow.max_skips = (int)n;
        } else if (strcmp(a, "--split-lights") == 0) {
            o.shadow.split_lights = 1;
        } else if (strcmp(a, "--split-direct") == 0) {
            o.shadow.split_direct = 1;
        } else if (strcmp(a, "--scattered") == 0) {
            o.shadow.scattered = 1;
        } else if (strcmp(a, "--channel-names") == 0) {
            NEED_VALUE();
            if (strcmp(v, "compositor") != 0 && strcmp(v, "paper") != 0)
                return cli_usage_error("--channel-names takes compositor or paper, not \"%s\"", v);
            layer_names_scheme_parse(v, &o.shadow.channel_names);
        } else if (strcmp(a, "--plain") == 0) {
            o.plain = true;
        } else if (strcmp(a, "--reference") == 0) {
            NEED_VALUE();
            if (strncmp(v, "invisible:", 10) != 0 && strncmp(v, "blackbody:", 10) != 0)
                return cli_usage_error("--reference takes invisible:NAME or blackbody:NAME, not "
                                       "\"%s\"",
                                       v);
            o.shadow.reference = v;
        } else if (strcmp(a, "--time") == 0) {
            NEED_VALUE();
            if (!parse_seconds(v, &o.time_budget) || !(o.time_budget > 0))
                return cli_usage_error("--time takes a positive number of seconds, not \"%s\"", v);
        } else if (strcmp(a, "--target-noise") == 0) {
            NEED_VALUE();
            float p;
            if (!parse_float(v, &p) || !(p > 0 && p < 1e6f))
                return cli_usage_error("--target-noise takes a positive number, not \"%s\"", v);
            o.target_noise = p;
        } else if (strcmp(a, "--min-spp") == 0 || strcmp(a, "--max-spp") == 0) {
            NEED_VALUE();
            if (!parse_int(v, 1, 1 << 24, &n))
                return cli_usage_error("%s takes a positive integer", a);
            if (a[2] == 'm' && a[3] == 'i')
                o.min_spp = (int)n;
            else
                o.max_spp = (int)n;
        } else if (strcmp(a, "--checkpoint") == 0) {
            NEED_VALUE();
            o.checkpoint = v;
        } else if (strcmp(a, "--checkpoint-every") == 0) {
            NEED_VALUE();
            if (!parse_seconds(v, &o.checkpoint_every))
                return cli_usage_error("--checkpoint-every takes a number of seconds, not \"%s\"",
                                       v);
        } else if (strcmp(a, "--resume") == 0) {
            NEED_VALUE();
            o.resume = v;
        } else if (strcmp(a, "--part") == 0) {
            NEED_VALUE();
            if (cli_farm_parse_part(v, &o.part, &o.nparts))
                return 2;
        } else if (strcmp(a, "--sample-range") == 0) {
            NEED_VALUE();
            if (cli_farm_parse_range(v, &o.sample_begin, &o.sample_end))
                return 2;
        } else if (strcmp(a, "--stats") == 0) {
            NEED_VALUE();
            stats_path = v;
        } else if (a[0] == '-' && a[1]) {
            return cli_usage_error("unknown option \"%s\"", a);
        } else if (!scene_path) {
            scene_path = a;
        } else {
            return cli_usage_error("more than one scene given (\"%s\")", a);
        }
#undef NEED_VALUE
    }
    if (!scene_path)
        return cli_usage_error("%s", "render needs a scene file");
    if (o.plain && o.shadow.reference)
        return cli_usage_error("%s", "--plain and --reference exclude each other");
    if ((o.min_spp || o.max_spp) && !(o.target_noise > 0))
        return cli_usage_error("%s", "--min-spp and --max-spp go with --target-noise");
    if (o.min_spp && o.max_spp && o.min_spp > o.max_spp)
        return cli_usage_error("%s", "--min-spp is above --max-spp");
    if (o.resume && !o.checkpoint)
        o.checkpoint = o.resume;
    /* The statistics report per-pixel errors. */
    if (stats_path)
        o.squares = true;

    scene s;
    if (builder_load_file(scene_path, &s) != SL_OK)
        return 1;
    char out_path[4096];
    if (o.output)
        snprintf(out_path, sizeof out_path, "%s", o.output);
    else
        render_default_output(&s, out_path, sizeof out_path);
    render_result r;
    int rc = 0;
    stop_signal = 0;
    o.stop = &stop_signal;
    catch_signals(true);
    sl_status st = render_scene(&s, &o, &r);
    /* From here a first signal no longer waits: the image is being written. */
    int sig = stop_signal;
    if (!sig)
        catch_signals(false);
    if (st != SL_OK) {
        rc = 1;
    } else {
        if (render_write(&s, &o, &r, out_path) != SL_OK)
            rc = 1;
        else if (!o.quiet)
            fprintf(stderr, "wrote %s\n", out_path);
        if (stats_path && stats_write_json(stats_path, &s, &o, &r) != SL_OK)
            rc = 1;
        if (r.interrupted) {
            fprintf(stderr, "interrupted by %s: pixels have %u to %u samples%s%s%s\n",
                    sig == SIGTERM ? "SIGTERM" : "SIGINT", r.spp_min, r.spp,
                    o.checkpoint ? "; resume with --resume " : "", o.checkpoint ? o.checkpoint : "",
                    rc ? " (the image could not be written)" : "");
            rc = sig == SIGTERM ? 143 : 130;
        }
        render_result_free(&r);
    }
    scene_free(&s);
    return rc;
}
