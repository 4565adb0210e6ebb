/* OpenEXR input: as an image texture (decoded, MIP-mapped), and as the input
 * of `info` (with a contact sheet), `composite` (edits of the layer "Ball",
 * written as EXR), `merge` (the file as the only part, and twice) and
 * `split` (its layers as files), through the commands themselves. */
#include "cli/cli.h"
#include "fuzz.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_setup();
    return 0;
}

static int run(int (*cmd)(int, char **), int argc, const char **argv)
{
    return cmd(argc, (char **)argv);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_input("in.exr", data, size);
    fuzz_texture(path);
    int errors;
    char sheet[256], out[256];
    snprintf(sheet, sizeof sheet, "%s/sheet.png", fuzz_scratch);
    snprintf(out, sizeof out, "%s/out.exr", fuzz_scratch);
    const char *info[] = {path, "--contact-sheet", sheet, "--thumb", "8", NULL};
    errors = error_error_count();
    int rc = run(cli_info, 5, info);
    fuzz_reported(rc ? SL_ERROR : SL_OK, errors);
    const char *comp[] = {path, "-o", out, "--strength", "Ball=0.5", "--blur", "Ball=1", NULL};
    errors = error_error_count();
    rc = run(cli_composite, 7, comp);
    /* Status 2 (usage) is the layer "Ball" missing; 1 must have been reported. */
    fuzz_reported(rc == 1 ? SL_ERROR : SL_OK, errors);
    for (int twice = 0; twice < 2; twice++) {
        const char *merge[] = {path, "-o", out, "--no-preview", "--quiet", path, NULL};
        errors = error_error_count();
        rc = run(cli_merge, twice ? 6 : 5, merge);
        fuzz_reported(rc == 1 ? SL_ERROR : SL_OK, errors);
    }
    char dir[256];
    snprintf(dir, sizeof dir, "%s/split", fuzz_scratch);
    const char *split[] = {path, dir, "--no-preview", "--quiet", NULL};
    errors = error_error_count();
    rc = run(cli_split, 4, split);
    fuzz_reported(rc == 1 ? SL_ERROR : SL_OK, errors);
    return 0;
}
