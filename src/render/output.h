/* output: what a finished render writes and says.
 *
 * The EXR (one multi-layer file, or one per layer when the scene's shadow
 * integrator says singlefile false) with the render's settings as
 * shadowlayers.* attributes, the PNG previews beside it, and the summary on
 * stderr. Adaptive and interrupted renders, whose pixels have different
 * sample counts, also get a per-pixel `Samples` channel. */
#ifndef SL_OUTPUT_H
#define SL_OUTPUT_H

#include <stddef.h>

#include "render/render.h"

/* Writes r's layers to path (and previews unless o->previews is off). */
sl_status output_write(const scene *s, const render_options *o, const render_result *r,
                       const char *path);

/* The default output path for s: the Film filename with extension .exr,
 * in the working directory. */
void output_default_path(const scene *s, char *buf, size_t n);

/* The "rendered WxH at N spp ..." lines on stderr (nothing when quiet), and
 * the warning about dropped samples. */
void output_summary(const render_options *o, const render_result *r);

#endif
