/* stats: a render's statistics as JSON (--stats FILE.json). */
#ifndef SL_STATS_H
#define SL_STATS_H

#include "render/render.h"

/* Writes time, samples, rays and their rates, the path length histogram,
 * light connections reaching no layer, dropped samples, the time budget and
 * adaptive figures when used, and per layer its mean value (and, with sums
 * of squares, its worst and median per-pixel relative standard error, over
 * the pixels it is non-zero in; for Shadow.* layers relative to the
 * unshadowed value |I| + |S|, as adaptive sampling measures it).
 * Written to a temporary file and renamed. */
sl_status stats_write_json(const char *path, const scene *s, const render_options *o,
                           const render_result *r);

#endif
