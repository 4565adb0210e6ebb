/* merge: the frame from the partial EXRs of a render farm (render --part,
 * --sample-range).
 *
 * Parts must come from the same scene and settings (their fingerprints and
 * every attribute that is not per part agree), and for every pixel the parts
 * that hold it must cover its sample indices from 0 without gap or overlap,
 * to the same end for every pixel. The sums are added in the order of the
 * parts' first sample index, starting from zero: parts of disjoint pixels give
 * the full render's sums exactly, so the same EXR bits; sample ranges give
 * the full render up to float rounding (the bound is in docs/NOTES.md). */
#ifndef SL_MERGE_H
#define SL_MERGE_H

#include <stdbool.h>

#include "base/error.h"

sl_status merge_parts(const char *const *paths, int n, const char *out, bool previews, bool quiet);

#endif
