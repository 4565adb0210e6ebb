/* builder: turns the parser's directives into a scene.
 *
 * Owns the graphics state of pbrt-v3 (transform stack, current material and
 * area light, named materials, textures and coordinate systems, object
 * definitions) and emits plain scene records. Every error names the file
 * location of the directive or parameter at fault. */
#ifndef SL_BUILDER_H
#define SL_BUILDER_H

#include "scene/scene.h"

/* Parses the pbrt-v3 file at path into *out (zeroed first). On failure the
 * error has been reported and *out holds nothing to free. */
sl_status builder_load_file(const char *path, scene *out);

/* Same for scene text in memory (tests); includes are relative to the
 * current directory. */
sl_status builder_load_string(const char *name, const char *text, scene *out);

#endif
