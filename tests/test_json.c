/* base/json: one escaping rule for every JSON writer, numbers without inf or
 * NaN, and text that is kept as a number only when it reads as one. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/json.h"
#include "check.h"

/* What the writers wrote, as a C string. */
static char out[1024];

static void capture_string(const char *s)
{
    FILE *m = fmemopen(out, sizeof out, "w");
    json_string(m, s);
    fclose(m);
}

static void capture_number(double v)
{
    FILE *m = fmemopen(out, sizeof out, "w");
    json_number(m, v);
    fclose(m);
}

static void capture_text(const char *s)
{
    FILE *m = fmemopen(out, sizeof out, "w");
    json_number_or_string(m, s);
    fclose(m);
}

int main(void)
{
    capture_string("plain");
    CHECK(strcmp(out, "\"plain\"") == 0);
    capture_string(NULL);
    CHECK(strcmp(out, "\"\"") == 0);
    capture_string("a\"b\\c");
    CHECK(strcmp(out, "\"a\\\"b\\\\c\"") == 0);
    capture_string("line\nnext\ttab\x01");
    CHECK(strcmp(out, "\"line\\nnext\\u0009tab\\u0001\"") == 0);
    capture_string("</script>");
    CHECK(strcmp(out, "\"\\u003c/script>\"") == 0);
    capture_string("caf\xc3\xa9");
    CHECK(strcmp(out, "\"caf\xc3\xa9\"") == 0);

    capture_number(0.5);
    CHECK(strcmp(out, "0.5") == 0);
    capture_number(1.0 / 3.0);
    CHECK(strcmp(out, "0.333333333") == 0);
    capture_number(INFINITY);
    CHECK(strcmp(out, "null") == 0);
    capture_number(NAN);
    CHECK(strcmp(out, "null") == 0);

    capture_text("42");
    CHECK(strcmp(out, "42") == 0);
    capture_text("-1.5e3");
    CHECK(strcmp(out, "-1.5e3") == 0);
    capture_text("inf");
    CHECK(strcmp(out, "\"inf\"") == 0);
    capture_text("0x10");
    CHECK(strcmp(out, "\"0x10\"") == 0);
    capture_text("");
    CHECK(strcmp(out, "\"\"") == 0);
    capture_text("Glass,Box");
    CHECK(strcmp(out, "\"Glass,Box\"") == 0);
    return check_done("test_json");
}
