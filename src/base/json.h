/* json: the pieces of JSON text the writers share (--stats, info --json, the
 * metadata of view's page), with one escaping rule for all of them. */
#ifndef SL_JSON_H
#define SL_JSON_H

#include <stdio.h>

/* s as a JSON string literal (NULL: ""). '"' and '\' are escaped, newline as
 * \n, other control characters as \u00XX, and '<' as \u003c so that the text
 * is also safe inside an HTML <script> element (a JSON reader sees the same
 * string). Other bytes, UTF-8 included, pass unchanged. */
void json_string(FILE *f, const char *s);

/* v with 9 significant digits; null when not finite (JSON has no inf or NaN). */
void json_number(FILE *f, double v);

/* The text as it is when it reads as a finite JSON-style number (digits,
 * sign, point, exponent), else as a string: for values stored as text. */
void json_number_or_string(FILE *f, const char *text);

#endif
