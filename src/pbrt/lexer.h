/* lexer: tokens of pbrt scene files.
 *
 * Tokens are bare identifiers (WorldBegin, true), quoted strings with the
 * escapes \" \\ \n \t (and \r \b \f \'), numbers (1, -2.5, .5, +1e-3), the
 * brackets [ and ], and nothing else; `#` starts a comment to the end of the
 * line. Every token carries its file:line:col (columns from 1, a tab counts as
 * one column).
 *
 * The whole input is held in one buffer owned by the lexer; strings are
 * unescaped in place there, so token text stays valid until lexer_free and no
 * per-token allocation happens. */
#ifndef SL_LEXER_H
#define SL_LEXER_H

#include <stdbool.h>
#include <stddef.h>

#include "base/error.h"

typedef enum token_kind {
    TOK_EOF,
    TOK_IDENT,
    TOK_STRING,
    TOK_NUMBER,
    TOK_LBRACKET,
    TOK_RBRACKET
} token_kind;

typedef struct token {
    token_kind kind;
    src_loc loc;      /* where the token starts (the opening quote of a string) */
    const char *text; /* IDENT: not NUL-terminated, use len; STRING: unescaped, NUL-terminated;
                         NUMBER: the raw spelling, not NUL-terminated */
    size_t len;       /* length of text (for STRING, of the unescaped value) */
    double num;       /* NUMBER: the value */
} token;

typedef struct lexer {
    char *buf; /* the input, owned, NUL-terminated */
    size_t len, pos;
    int line, col;
    const char *file; /* interned */
} lexer;

/* The largest scene (or Include) file read, in bytes. */
#define LEXER_MAX_BYTES ((size_t)1 << 30)

/* Reads the file at `path` fully: a regular file of at most LEXER_MAX_BYTES.
 * On failure reports "cannot read" at `where` (use a zero src_loc for none)
 * and leaves lx empty (lexer_free is still safe).
 * The file name in token locations is `path` as given, interned. */
sl_status lexer_init_file(lexer *lx, const char *path, src_loc where);

/* Lexes a copy of `text` (which may be freed afterwards); `name` is the file
 * name in locations. */
sl_status lexer_init_string(lexer *lx, const char *name, const char *text);

/* Frees the buffer; token texts become invalid. Safe on a zeroed lexer. */
void lexer_free(lexer *lx);

/* Stores the next token in *t (TOK_EOF at the end, repeatedly). On a lexical
 * error (unterminated string, bad escape, invalid number, stray character)
 * reports it with its location and returns SL_ERROR. */
sl_status lexer_next(lexer *lx, token *t);

/* True if an IDENT token spells exactly `s`. */
bool lexer_token_is(const token *t, const char *s);

/* A short description of a token for messages, e.g. `"Shape"`, `number 3`, `'['`,
 * `end of file`; written into buf (always NUL-terminated). */
const char *lexer_describe(const token *t, char *buf, size_t size);

#endif
