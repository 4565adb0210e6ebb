/* info: what an EXR holds (layers, channels, statistics, render settings),
 * as text or JSON, and a PNG contact sheet of its layers with their names. */
#ifndef SL_INFO_H
#define SL_INFO_H

#include <stdbool.h>
#include <stdio.h>

#include "base/error.h"
#include "io/exr.h"

/* Prints the size, every layer (channels grouped by the name before their
 * last dot; "" is the image) with mean and max per channel over the finite
 * values, the count of non-finite values when there are any, and the
 * header attributes named shadowlayers.*. */
void info_print(FILE *f, const exr_image *img, const char *path, bool json);

/* Writes a contact sheet: every layer (its R, G, B, or its first channel as
 * grey) shrunk by a box filter to at most `thumb` pixels a side, scaled by
 * 2^exposure, with its name under it, in rows of at most four. */
sl_status info_contact_sheet(const exr_image *img, const char *out_path, float exposure, int thumb);

/* The 3x5 bitmap font: draws text at (x, y) into an interleaved RGB float
 * image, each font pixel `scale` pixels wide, in colour v; clipped to the
 * image. Characters outside ASCII 32..126 draw as '?'. The advance is
 * 4 * scale pixels per character. */
void info_draw_text(float *rgb, int width, int height, int x, int y, int scale, float v,
                    const char *text);

#endif
