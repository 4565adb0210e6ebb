/* tiles: the frame cut in square tiles (the unit of work of threads, MPI
 * ranks and farm parts), and the deal of tiles into the parts of a farm.
 *
 * Tiles are numbered row by row. The deal puts the tiles in a fixed
 * pseudo-random order (a hash of the tile number) and deals them round-robin,
 * so each of N parts gets ntiles/N tiles (one more for the first ones) spread
 * over the whole frame: parts cost about the same however the cost varies
 * over the image. It depends on the tile count and N only. */
#ifndef SL_TILES_H
#define SL_TILES_H

#include "base/error.h"

#define TILES_SIZE 16

/* Tiles of a width x height film. */
int tiles_count(int width, int height);
/* Pixels [x0, x1) x [y0, y1) of tile t. */
void tiles_rect(int width, int height, int t, int *x0, int *y0, int *x1, int *y1);
/* The part (1..nparts) of each tile: part_of[ntiles]. */
sl_status tiles_deal(int ntiles, int nparts, int *part_of);
/* The tiles of part `part` (1..nparts), ascending, in *list (malloc'd); *n their count. */
sl_status tiles_of_part(int ntiles, int part, int nparts, int **list, int *n);

#endif
