/* Bad input never crashes the scene builder: every prefix of the demo scene,
 * and the scene with single bytes replaced, either loads or fails with an
 * error, never a crash (the sanitizer build checks memory too). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "load/builder.h"
#include "check.h"
#include "check_files.h"
#include "render/render.h"
#include "base/rng.h"

/* Occurrences of word in s. */
static int count_words(const char *s, const char *word)
{
    int k = 0;
    for (const char *p = strstr(s, word); p; p = strstr(p + 1, word))
        k++;
    return k;
}

int main(void)
{
    const char *src = getenv("SL_SOURCE_DIR");
    char path[4096];
    snprintf(path, sizeof path, "%s/scenes/demo.pbrt", src ? src : "..");
    size_t n;
    char *text = (char *)read_all(path, &n);
    if (!text) {
        printf("cannot read %s; skipped\n", path);
        return 77;
    }
    error_set_quiet(true);
    /* freopen keeps the expected error messages out of the log. */
    if (!freopen("/dev/null", "w", stderr))
        return 1;
    scene s;
    CHECK(builder_load_string("demo.pbrt", text, &s) == SL_OK);
    scene_free(&s);

    /* A prefix without the whole WorldBegin, or one that ends inside an
     * AttributeBegin block, must be refused; one that ends right after a
     * block closes loads. */
    const char *wb = strstr(text, "WorldBegin");
    const char *first_end = strstr(text, "AttributeEnd\n");
    CHECK(wb && first_end);
    size_t world_end = wb ? (size_t)(wb - text) + strlen("WorldBegin") : n;
    int loaded = 0, failed = 0, wrongly_loaded = 0;
    char *buf = malloc(n + 1);
    size_t step = getenv("SL_TEST_QUICK") ? 7 : 1;
    size_t closed_len = first_end ? (size_t)(first_end - text) + strlen("AttributeEnd\n") : 0;
    for (size_t len = 0; len < n; len += step) {
        if (len + step > closed_len && len < closed_len)
            len = closed_len; /* the prefix that must load is always among them */
        memcpy(buf, text, len);
        buf[len] = '\0';
        bool open = count_words(buf, "AttributeBegin") > count_words(buf, "AttributeEnd");
        if (builder_load_string("prefix.pbrt", buf, &s) == SL_OK) {
            loaded++;
            wrongly_loaded += len < world_end || open;
            CHECK(len != closed_len || !open);
            scene_free(&s);
        } else {
            failed++;
            CHECK(len != closed_len);
        }
    }
    CHECK(wrongly_loaded == 0);
    CHECK(loaded > 0 && failed > 0);

    static const char junk[] = "\"[]#0-.e \nAWx";
    rng r;
    rng_seed(&r, 1, 99);
    int mutations = getenv("SL_TEST_QUICK") ? 300 : 2000, rendered = 0;
    for (int k = 0; k < mutations; k++) {
        memcpy(buf, text, n + 1);
        for (int j = 0; j < 3; j++)
            buf[rng_u32(&r) % n] = junk[rng_u32(&r) % (sizeof junk - 1)];
        if (builder_load_string("mutated.pbrt", buf, &s) != SL_OK)
            continue;
        /* Whatever loads also renders (tiny) without crashing. */
        if (rendered < 40) {
            render_options o = render_options_default();
            o.quiet = true;
            o.previews = false;
            o.threads = 1;
            o.spp = 1;
            o.width = 6;
            o.height = 4;
            render_result res;
            if (render_scene(&s, &o, &res) == SL_OK)
                render_result_free(&res);
            rendered++;
        }
        scene_free(&s);
    }
    CHECK(rendered > 0);
    free(buf);
    free(text);
    /* Reaching here without a crash is the point; report on stdout. */
    printf("prefixes: %d loaded, %d refused; %d mutations survived, %d rendered\n", loaded, failed,
           mutations, rendered);
    return check_done("test_builder_robust");
}
