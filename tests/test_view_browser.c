/* The page of `shadowlayers view` in a real headless chromium: it loads with
 * no network, a slider, a picker and a toggle recompute it, and its pixels
 * match what `composite` writes for the same settings and a hand computation.
 * Runs tests/browser/view_test.mjs with node; skips (77) without node,
 * chromium or playwright-core (tools/deps-browser.sh installs them). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "io/exr.h"
#include "io/pngio.h"

#define W 24
#define H 16
#define NPIX (W * H)

static char dir[256];

static int run(const char *cmd)
{
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static unsigned char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *b = malloc((size_t)n + 1);
    *len = b ? fread(b, 1, (size_t)n, f) : 0;
    if (b)
        b[*len] = 0;
    fclose(f);
    return b;
}

/* The preview encoding, in double: the page and pngio must agree with it to 1 code. */
static double srgb8(double v)
{
    if (!(v > 0))
        return 0;
    if (v >= 1)
        return 255;
    double e = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1 / 2.4) - 0.055;
    return floor(e * 255 + 0.5);
}

int main(void)
{
    const char *binary = getenv("SL_BINARY"), *source = getenv("SL_SOURCE_DIR");
    if (!binary || !source) {
        printf("SL_BINARY or SL_SOURCE_DIR is not set; skipped\n");
        return 77;
    }
    if (run("command -v node >/dev/null 2>&1") != 0) {
        printf("skipped: node is missing (apt-get install nodejs npm)\n");
        return 77;
    }
    const char *chromium = getenv("SL_CHROMIUM") ? getenv("SL_CHROMIUM") : "/usr/bin/chromium";
    if (access(chromium, X_OK) != 0) {
        printf("skipped: %s is missing (tools/deps-browser.sh installs it)\n", chromium);
        return 77;
    }
    char path[1024];
    snprintf(path, sizeof path, "%s/tests/browser/node_modules/playwright-core/package.json",
             source);
    if (access(path, R_OK) != 0) {
        printf("skipped: playwright-core is missing in tests/browser (tools/deps-browser.sh)\n");
        return 77;
    }
    snprintf(dir, sizeof dir, "/tmp/sl_view_XXXXXX");
    if (!mkdtemp(dir))
        return 1;

    /* Layers made here: an image with a range of values and three casters,
     * one with a sub-layer the page must leave out. */
    static float img[NPIX * 3], sa[NPIX * 3], sb[NPIX * 3], sc[NPIX * 3], sa0[NPIX * 3];
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                int i = (y * W + x) * 3 + c;
                img[i] = 0.02f * (float)x + 0.01f * (float)(y * (c + 1));
                sa[i] = x < W / 2 ? 0.25f + 0.05f * (float)c : 0.0f;
                sb[i] = y >= H / 2 ? 0.3f : 0.01f * (float)x;
                sc[i] = (x + y) % 3 == 0 ? 0.4f : 0.0f;
                sa0[i] = 0.5f * sa[i];
            }
    exr_layer layers[] = {{"", 3, img},
                          {"Shadow.A", 3, sa},
                          {"Shadow.A.Light0", 3, sa0},
                          {"Shadow.B", 3, sb},
                          {"Shadow.C", 3, sc}};
    char exr_path[512], page[512], cmd[8192];
    snprintf(exr_path, sizeof exr_path, "%s/in.exr", dir);
    snprintf(page, sizeof page, "%s/page.html", dir);
    CHECK(exr_write(exr_path, W, H, layers, 5, NULL, 0) == SL_OK);

    snprintf(cmd, sizeof cmd, "%s view %s -o %s", binary, exr_path, page);
    CHECK(run(cmd) == 0);
    size_t plen = 0;
    unsigned char *html = read_all(page, &plen);
    CHECK(html != NULL);
    if (html) { /* self-contained: no URL to fetch anything from */
        CHECK(!strstr((char *)html, "http:") && !strstr((char *)html, "https:"));
        CHECK(!strstr((char *)html, "src=") && !strstr((char *)html, "href="));
        CHECK(!strstr((char *)html, "A.Light0"));
    }
    free(html);

    /* The same settings as the actions below, through composite. */
    const char *edits = "--exposure 0.5 --strength A=0.3 --tint B=#ffcc99 --strength C=0";
    snprintf(cmd, sizeof cmd,
             "%s composite %s -o %s/expected.png %s && %s composite %s -o %s/plain.png", binary,
             exr_path, dir, edits, binary, exr_path, dir);
    CHECK(run(cmd) == 0);

    /* A user's moves: exposure typed in, the strength slider moved with the
     * arrow keys (1 - 70 steps of 0.01), a tint picked, a caster switched off. */
    const char *actions = "[{\"id\":\"exposure\",\"fill\":\"0.5\"},"
                          "{\"id\":\"strength-0\",\"press\":\"ArrowLeft\",\"times\":70},"
                          "{\"id\":\"tint-1\",\"fill\":\"#ffcc99\"},"
                          "{\"id\":\"on-2\",\"click\":true}]";
    snprintf(cmd, sizeof cmd, "cd %s/tests/browser && node view_test.mjs %s %s '%s'", source, page,
             dir, actions);
    int rc = run(cmd);
    if (rc == 77) {
        printf("skipped: the browser could not be started\n");
        return 77;
    }
    CHECK(rc == 0);

    char p[600];
    size_t n_before = 0, n_after = 0, n_cmd = 0;
    snprintf(p, sizeof p, "%s/before.rgba", dir);
    unsigned char *before = read_all(p, &n_before);
    snprintf(p, sizeof p, "%s/after.rgba", dir);
    unsigned char *after = read_all(p, &n_after);
    snprintf(p, sizeof p, "%s/command.txt", dir);
    char *shown = (char *)read_all(p, &n_cmd);
    CHECK(before && after && n_before == NPIX * 4 && n_after == NPIX * 4);
    CHECK(shown && strstr(shown, edits));
    if (shown && !strstr(shown, edits))
        fprintf(stderr, "the page shows: %s\n", shown);

    int wx, hx, ncx, wp, hp, ncp;
    float *expected = NULL, *plain = NULL;
    snprintf(p, sizeof p, "%s/expected.png", dir);
    CHECK(pngio_read(p, &wx, &hx, &ncx, &expected) == SL_OK && wx == W && hx == H && ncx == 3);
    snprintf(p, sizeof p, "%s/plain.png", dir);
    CHECK(pngio_read(p, &wp, &hp, &ncp, &plain) == SL_OK && wp == W && hp == H && ncp == 3);

    if (before && after && expected && plain && n_after == NPIX * 4 && ncx == 3 && ncp == 3) {
        int max_comp = 0, max_hand = 0, max_plain = 0, changed = 0, off_by_one = 0, off_hand = 0;
        double scale = pow(2.0, 0.5), tint[3] = {1.0, 0.8, 0.6};
        for (int i = 0; i < NPIX; i++) {
            CHECK(after[i * 4 + 3] == 255);
            for (int c = 0; c < 3; c++) {
                int j = i * 3 + c, a = after[i * 4 + c], b = before[i * 4 + c];
                int comp = (int)lrint(expected[j] * 255.0f), pl = (int)lrint(plain[j] * 255.0f);
                /* by hand: I + (1 - 0.3) S_A + (1 - t) S_B + S_C, then the preview */
                double o = (double)img[j] + 0.7 * (double)sa[j] + (1 - tint[c]) * (double)sb[j] +
                           (double)sc[j];
                int hand = (int)srgb8(scale * o);
                max_comp = abs(a - comp) > max_comp ? abs(a - comp) : max_comp;
                max_hand = abs(a - hand) > max_hand ? abs(a - hand) : max_hand;
                max_plain = abs(b - pl) > max_plain ? abs(b - pl) : max_plain;
                off_by_one += a != comp;
                off_hand += a != hand;
                changed += a != b;
            }
        }
        printf("page vs composite: max %d codes (%d of %d values differ); vs hand: max %d (%d "
               "differ); initial vs plain composite: max %d; values changed by the edits: %d\n",
               max_comp, off_by_one, NPIX * 3, max_hand, off_hand, max_plain, changed);
        /* Both compute in float32 the same way: a code may differ only where a
         * value falls on a rounding boundary (powf against Math.pow), so rarely. */
        CHECK(max_comp <= 1 && off_by_one <= NPIX * 3 / 100);
        CHECK(max_hand <= 1 && off_hand <= NPIX * 3 / 100);
        CHECK(max_plain <= 1);
        CHECK(changed > NPIX); /* the moves did something */
    }
    free(before);
    free(after);
    free(shown);
    free(expected);
    free(plain);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    run(cmd);
    return check_done("test_view_browser");
}
