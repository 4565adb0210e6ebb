/* view: one self-contained HTML page that recomposites the shadow layers live.
 *
 * The page embeds the image and every caster's layer (Shadow.<caster>, not
 * its sub-layers) as little-endian float32 in base64, and has an exposure
 * slider and, per caster, an on/off toggle, a strength slider and a tint
 * picker. It computes exactly what composite.h describes, in float32 like the
 * C code (Math.fround at every step), with the preview encoding of
 * pngio_write_preview, so that it shows what
 *   shadowlayers composite FILE -o OUT.png --exposure E --strength C=k --tint C=#rrggbb
 * writes (a caster switched off has k = 0; the tint is the picker's
 * components / 255). The page shows that command for its current settings.
 * It loads nothing from anywhere. A frame larger than 1920 x 1080 pixels is
 * embedded box-averaged by the smallest integer factor that brings it within
 * that (a 3840 x 2160 frame at half size), and the page says so. */
#ifndef SL_VIEW_H
#define SL_VIEW_H

#include <stdint.h>

#include "tools/composite.h"

/* Writes the page for src (decoded from in_path) to out_path, through a
 * temporary file renamed on success. */
sl_status view_write_page(const composite_source *src, const char *in_path, const char *out_path);
/* The pixel limit above which the page is scaled down (0 restores 1920 x
 * 1080); for tests. */
void view_set_max_pixels(int64_t pixels);

#endif
