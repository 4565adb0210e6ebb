/* Tests of the lexer: token kinds, texts, numbers, locations, errors. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "base/error.h"
#include "pbrt/lexer.h"

#define MAXTOK 64

/* Lexes text fully; returns the token count (EOF included) or -1 on error. */
static int lex_all(const char *text, token *toks, lexer *lx)
{
    if (lexer_init_string(lx, "t.pbrt", text) != SL_OK)
        return -1;
    for (int n = 0; n < MAXTOK; n++) {
        if (lexer_next(lx, &toks[n]) != SL_OK)
            return -1;
        if (toks[n].kind == TOK_EOF)
            return n + 1;
    }
    return MAXTOK;
}

static bool at(const token *t, token_kind k, int line, int col)
{
    return t->kind == k && t->loc.line == line && t->loc.col == col && t->loc.file &&
           strcmp(t->loc.file, "t.pbrt") == 0;
}

static void test_basic(void)
{
    token t[MAXTOK];
    lexer lx;
    const char *text = "WorldBegin\n"
                       "  Shape \"sphere\" \"float radius\" [ 2.5 ]  # a comment \"x\" [\n"
                       "\tTranslate\t1 -2 +3\n"
                       "# only a comment\n"
                       "AttributeEnd";
    int n = lex_all(text, t, &lx);
    CHECK(n == 13);
    if (n == 13) {
        CHECK(at(&t[0], TOK_IDENT, 1, 1) && lexer_token_is(&t[0], "WorldBegin"));
        CHECK(!lexer_token_is(&t[0], "World"));
        CHECK(!lexer_token_is(&t[0], "WorldBeginX"));
        CHECK(at(&t[1], TOK_IDENT, 2, 3) && t[1].len == 5);
        CHECK(at(&t[2], TOK_STRING, 2, 9) && strcmp(t[2].text, "sphere") == 0 && t[2].len == 6);
        CHECK(at(&t[3], TOK_STRING, 2, 18) && strcmp(t[3].text, "float radius") == 0);
        CHECK(at(&t[4], TOK_LBRACKET, 2, 33));
        CHECK(at(&t[5], TOK_NUMBER, 2, 35) && t[5].num == 2.5);
        CHECK(at(&t[6], TOK_RBRACKET, 2, 39));
        /* A tab counts as one column. */
        CHECK(at(&t[7], TOK_IDENT, 3, 2) && lexer_token_is(&t[7], "Translate"));
        CHECK(at(&t[8], TOK_NUMBER, 3, 12) && t[8].num == 1.0);
        CHECK(at(&t[9], TOK_NUMBER, 3, 14) && t[9].num == -2.0);
        CHECK(at(&t[10], TOK_NUMBER, 3, 17) && t[10].num == 3.0);
        /* After a comment line. */
        CHECK(at(&t[11], TOK_IDENT, 5, 1) && lexer_token_is(&t[11], "AttributeEnd"));
        CHECK(at(&t[12], TOK_EOF, 5, 13));
        /* EOF repeats. */
        token e;
        CHECK(lexer_next(&lx, &e) == SL_OK && e.kind == TOK_EOF);
        /* Strings stay valid after later tokens. */
        CHECK(strcmp(t[2].text, "sphere") == 0);
    }
    lexer_free(&lx);
}

static void test_numbers(void)
{
    token t[MAXTOK];
    lexer lx;
    int n = lex_all("0 42 -7 +1.5 .5 -.25 5. 1e3 2.5E-2 -1e+2 1.74846e-007 0.000000[3]", t, &lx);
    static const double want[] = {0,    42,    -7,   1.5,        0.5, -0.25, 5,
                                  1000, 0.025, -100, 1.74846e-7, 0,   3};
    CHECK(n == 16);
    if (n == 16) {
        int k = 0;
        for (int i = 0; i < n - 1; i++) {
            if (t[i].kind == TOK_NUMBER) {
                CHECK(t[i].num == want[k]);
                k++;
            }
        }
        CHECK(k == 13);
        CHECK(t[11].kind == TOK_NUMBER && t[12].kind == TOK_LBRACKET);
        CHECK(t[13].kind == TOK_NUMBER && t[14].kind == TOK_RBRACKET);
        CHECK(t[3].len == 4 && memcmp(t[3].text, "+1.5", 4) == 0);
    }
    lexer_free(&lx);
}

static void test_strings(void)
{
    token t[MAXTOK];
    lexer lx;
    int n = lex_all("\"a\\\"b\" \"back\\\\slash\" \"nl\\n tab\\t\" \"\" \"x\"\"y\"", t, &lx);
    CHECK(n == 7);
    if (n == 7) {
        CHECK(strcmp(t[0].text, "a\"b") == 0 && t[0].len == 3);
        CHECK(strcmp(t[1].text, "back\\slash") == 0);
        CHECK(strcmp(t[2].text, "nl\n tab\t") == 0);
        CHECK(t[3].kind == TOK_STRING && t[3].len == 0 && t[3].text[0] == '\0');
        /* Adjacent strings: the second starts right after the first's quote. */
        CHECK(at(&t[4], TOK_STRING, 1, 38) && strcmp(t[4].text, "x") == 0);
        CHECK(at(&t[5], TOK_STRING, 1, 41) && strcmp(t[5].text, "y") == 0);
    }
    lexer_free(&lx);

    /* A byte order mark is skipped; CRLF line ends count one line. */
    n = lex_all("\xef\xbb\xbf"
                "A\r\nB",
                t, &lx);
    CHECK(n == 3 && at(&t[0], TOK_IDENT, 1, 1) && at(&t[1], TOK_IDENT, 2, 1));
    lexer_free(&lx);

    /* Identifiers with digits and underscores; bare true/false. */
    n = lex_all("true false _x9", t, &lx);
    CHECK(n == 4 && lexer_token_is(&t[0], "true") && lexer_token_is(&t[1], "false") &&
          lexer_token_is(&t[2], "_x9"));
    lexer_free(&lx);
}

/* Captures what error_at prints by redirecting stderr to a temporary file. */
static char captured[4096];

static sl_status lex_capture(const char *text)
{
    fflush(stderr);
    FILE *tmp = tmpfile();
    if (!tmp)
        return SL_ERROR;
    int saved = dup(fileno(stderr));
    dup2(fileno(tmp), fileno(stderr));
    lexer lx;
    sl_status st = lexer_init_string(&lx, "bad.pbrt", text);
    token t;
    for (int i = 0; st == SL_OK && i < 100; i++) {
        st = lexer_next(&lx, &t);
        if (t.kind == TOK_EOF)
            break;
    }
    lexer_free(&lx);
    fflush(stderr);
    dup2(saved, fileno(stderr));
    close(saved);
    rewind(tmp);
    size_t n = fread(captured, 1, sizeof captured - 1, tmp);
    captured[n] = '\0';
    fclose(tmp);
    return st;
}

static void check_msg(const char *text, const char *msg)
{
    CHECK(lex_capture(text) == SL_ERROR);
    if (!strstr(captured, msg)) {
        fprintf(stderr, "expected \"%s\" in \"%s\"\n", msg, captured);
        CHECK(!"message");
    }
}

static void test_errors(void)
{
    check_msg("Shape \"sphere", "bad.pbrt:1:7: error: unterminated string");
    check_msg("A\n\tB \"x\ny\"", "bad.pbrt:2:4: error: unterminated string");
    check_msg("\"abc\\", "bad.pbrt:1:1: error: unterminated string");
    check_msg("  \"a\\qb\"", "bad.pbrt:1:5: error: unknown escape sequence \"\\q\"");
    check_msg("Translate 1 2x 3", "bad.pbrt:1:13: error: invalid number \"2x\"");
    check_msg("# c\n  1.2.3", "bad.pbrt:2:3: error: invalid number \"1.2.3\"");
    check_msg("x -", "bad.pbrt:1:3: error: invalid number \"-\"");
    check_msg("1e999", "bad.pbrt:1:1: error: invalid number \"1e999\"");
    check_msg("0x10", "bad.pbrt:1:1: error: invalid number \"0x10\"");
    check_msg("World{", "bad.pbrt:1:6: error: unexpected character '{'");
    check_msg("\n @", "bad.pbrt:2:2: error: unexpected character '@'");
    /* A comment may hide anything, and a file may end inside one. */
    CHECK(lex_capture("# \"unterminated { @") == SL_OK);
    CHECK(lex_capture("") == SL_OK);
}

static void test_describe(void)
{
    token t[MAXTOK];
    lexer lx;
    char buf[64];
    int n = lex_all("Shape \"s\" 3 [ ]", t, &lx);
    CHECK(n == 6);
    if (n == 6) {
        CHECK(strcmp(lexer_describe(&t[0], buf, sizeof buf), "\"Shape\"") == 0);
        CHECK(strcmp(lexer_describe(&t[1], buf, sizeof buf), "string \"s\"") == 0);
        CHECK(strcmp(lexer_describe(&t[2], buf, sizeof buf), "number 3") == 0);
        CHECK(strcmp(lexer_describe(&t[3], buf, sizeof buf), "'['") == 0);
        CHECK(strcmp(lexer_describe(&t[5], buf, sizeof buf), "end of file") == 0);
    }
    lexer_free(&lx);
}

static void test_file(void)
{
    lexer lx;
    int before = error_error_count();
    CHECK(lexer_init_file(&lx, "/nonexistent/dir/x.pbrt", (src_loc){0}) == SL_ERROR);
    CHECK(error_error_count() == before + 1);
    lexer_free(&lx);

    char path[] = "/tmp/sl_lexer_XXXXXX";
    int fd = mkstemp(path);
    CHECK(fd >= 0);
    if (fd < 0)
        return;
    const char *text = "Film\n \"image\"";
    CHECK(write(fd, text, strlen(text)) == (ssize_t)strlen(text));
    close(fd);
    CHECK(lexer_init_file(&lx, path, (src_loc){0}) == SL_OK);
    token t;
    CHECK(lexer_next(&lx, &t) == SL_OK && lexer_token_is(&t, "Film") &&
          strcmp(t.loc.file, path) == 0);
    CHECK(lexer_next(&lx, &t) == SL_OK && t.kind == TOK_STRING && t.loc.line == 2 &&
          t.loc.col == 2 && strcmp(t.text, "image") == 0);
    CHECK(lexer_next(&lx, &t) == SL_OK && t.kind == TOK_EOF);
    lexer_free(&lx);
    unlink(path);
}

int main(void)
{
    error_set_quiet(true);
    test_basic();
    test_numbers();
    test_strings();
    test_errors();
    test_describe();
    test_file();
    return check_done("test_lexer");
}
