#include "pbrt/lexer.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"

/* A UTF-8 byte order mark, which some editors write, is skipped. */
static void skip_bom(lexer *lx)
{
    if (lx->len >= 3 && memcmp(lx->buf, "\xef\xbb\xbf", 3) == 0)
        lx->pos = 3;
}

sl_status lexer_init_file(lexer *lx, const char *path, src_loc where)
{
    memset(lx, 0, sizeof *lx);
    unsigned char *data;
    size_t n;
    if (fileio_read_at(where, path, LEXER_MAX_BYTES, &data, &n) != SL_OK)
        return SL_ERROR;
    char *buf = (char *)data;
    lx->buf = buf;
    lx->len = n;
    lx->line = lx->col = 1;
    lx->file = error_intern(path);
    skip_bom(lx);
    return SL_OK;
}

sl_status lexer_init_string(lexer *lx, const char *name, const char *text)
{
    memset(lx, 0, sizeof *lx);
    size_t n = strlen(text);
    lx->buf = malloc(n + 1);
    if (!lx->buf)
        return error_msg("out of memory");
    memcpy(lx->buf, text, n + 1);
    lx->len = n;
    lx->line = lx->col = 1;
    lx->file = error_intern(name);
    skip_bom(lx);
    return SL_OK;
}

void lexer_free(lexer *lx)
{
    free(lx->buf);
    lx->buf = NULL;
    lx->len = lx->pos = 0;
}

/* Characters that end a bare word or number. */
static bool is_delim(char c)
{
    return c == '\0' || c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v' ||
           c == '[' || c == ']' || c == '"' || c == '#';
}

static bool is_ident_start(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}

static bool is_ident_char(char c)
{
    return is_ident_start(c) || (c >= '0' && c <= '9');
}

static bool is_number_char(char c)
{
    return (c >= '0' && c <= '9') || c == '+' || c == '-' || c == '.' || c == 'e' || c == 'E';
}

/* Advances over one character, keeping line and column. */
static void advance(lexer *lx)
{
    if (lx->buf[lx->pos] == '\n') {
        lx->line++;
        lx->col = 1;
    } else {
        lx->col++;
    }
    lx->pos++;
}

static sl_status lex_string(lexer *lx, token *t)
{
    advance(lx);                   /* the opening quote */
    char *out = lx->buf + lx->pos; /* unescaped text is written over the input */
    char *start = out;
    for (;;) {
        if (lx->pos >= lx->len || lx->buf[lx->pos] == '\n')
            return error_at(t->loc, "unterminated string");
        char c = lx->buf[lx->pos];
        if (c == '"') {
            advance(lx);
            break;
        }
        if (c == '\\') {
            src_loc at = {lx->file, lx->line, lx->col};
            advance(lx);
            if (lx->pos >= lx->len)
                return error_at(t->loc, "unterminated string");
            char e = lx->buf[lx->pos];
            switch (e) {
            case 'n':
                c = '\n';
                break;
            case 't':
                c = '\t';
                break;
            case 'r':
                c = '\r';
                break;
            case 'b':
                c = '\b';
                break;
            case 'f':
                c = '\f';
                break;
            case '"':
                c = '"';
                break;
            case '\'':
                c = '\'';
                break;
            case '\\':
                c = '\\';
                break;
            default:
                if (e == '\n')
                    return error_at(t->loc, "unterminated string");
                return error_at(at, "unknown escape sequence \"\\%c\" in string", e);
            }
        }
        *out++ = c;
        advance(lx);
    }
    /* The value is never longer than its spelling, so the terminator fits at
     * or before the closing quote. */
    *out = '\0';
    t->kind = TOK_STRING;
    t->text = start;
    t->len = (size_t)(out - start);
    return SL_OK;
}

static sl_status lex_word(lexer *lx, token *t)
{
    const char *start = lx->buf + lx->pos;
    size_t n = 0;
    while (!is_delim(start[n]))
        n++;
    char c0 = start[0];
    if (is_ident_start(c0)) {
        for (size_t i = 1; i < n; i++)
            if (!is_ident_char(start[i])) {
                src_loc at = {lx->file, lx->line, lx->col + (int)i};
                return error_at(at, "unexpected character '%c' in \"%.*s\"", start[i], (int)n,
                                start);
            }
        t->kind = TOK_IDENT;
    } else if (is_number_char(c0)) {
        bool ok = true;
        for (size_t i = 0; i < n; i++)
            ok = ok && is_number_char(start[i]);
        char *end = NULL;
        double v = 0.0;
        if (ok) {
            errno = 0;
            v = strtod(start, &end);
            /* Overflow to infinity is an error; underflow to 0 is fine. */
            ok = end == start + n && !(errno == ERANGE && (v > 1.0 || v < -1.0));
        }
        if (!ok)
            return error_at(t->loc, "invalid number \"%.*s\"", (int)n, start);
        t->kind = TOK_NUMBER;
        t->num = v;
    } else {
        unsigned char uc = (unsigned char)c0;
        if (uc >= 0x20 && uc < 0x7f)
            return error_at(t->loc, "unexpected character '%c'", c0);
        return error_at(t->loc, "unexpected character (byte 0x%02x)", uc);
    }
    t->text = start;
    t->len = n;
    /* Words never contain newlines, so the column moves by n. */
    lx->pos += n;
    lx->col += (int)n;
    return SL_OK;
}

sl_status lexer_next(lexer *lx, token *t)
{
    memset(t, 0, sizeof *t);
    for (;;) {
        if (lx->pos >= lx->len) {
            t->kind = TOK_EOF;
            t->loc = (src_loc){lx->file, lx->line, lx->col};
            t->text = "";
            return SL_OK;
        }
        char c = lx->buf[lx->pos];
        if (c == '#') {
            while (lx->pos < lx->len && lx->buf[lx->pos] != '\n')
                advance(lx);
        } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v') {
            advance(lx);
        } else {
            break;
        }
    }
    t->loc = (src_loc){lx->file, lx->line, lx->col};
    char c = lx->buf[lx->pos];
    if (c == '[' || c == ']') {
        t->kind = c == '[' ? TOK_LBRACKET : TOK_RBRACKET;
        t->text = lx->buf + lx->pos;
        t->len = 1;
        advance(lx);
        return SL_OK;
    }
    if (c == '"')
        return lex_string(lx, t);
    return lex_word(lx, t);
}

bool lexer_token_is(const token *t, const char *s)
{
    return t->kind == TOK_IDENT && strlen(s) == t->len && memcmp(t->text, s, t->len) == 0;
}

const char *lexer_describe(const token *t, char *buf, size_t size)
{
    switch (t->kind) {
    case TOK_EOF:
        snprintf(buf, size, "end of file");
        break;
    case TOK_IDENT:
        snprintf(buf, size, "\"%.*s\"", (int)(t->len > 60 ? 60 : t->len), t->text);
        break;
    case TOK_STRING:
        snprintf(buf, size, "string \"%.60s\"", t->text);
        break;
    case TOK_NUMBER:
        snprintf(buf, size, "number %.*s", (int)(t->len > 60 ? 60 : t->len), t->text);
        break;
    case TOK_LBRACKET:
        snprintf(buf, size, "'['");
        break;
    case TOK_RBRACKET:
        snprintf(buf, size, "']'");
        break;
    }
    return buf;
}
