/* passes: rendering over tiles and threads, one pass after another.
 *
 * A pass brings every pixel still active up to the pass's target sample
 * count. Threads take 16x16 tiles in turn; a pixel's samples are summed in
 * index order by one thread, and sample i of pixel (x, y) is a pure function
 * of the settings and (x, y, i), so the film does not depend on the thread
 * count or on the pass sizes (which follow the clock to keep checkpoints and
 * time budgets on schedule). Progress is drawn on a terminal. */
#ifndef SL_PASSES_H
#define SL_PASSES_H

#include <signal.h>
#include <stdatomic.h>

#include "render/adaptive.h"
#include "render/bdpt.h"
#include "render/checkpoint.h"
#include "render/integrator.h"
#include "render/render.h"
#include "shading/camera.h"

typedef struct passes_job {
    /* Set up by the caller. */
    integrator it;
    bool bidirectional; /* bdpt instead of the path tracer */
    bool packets;       /* camera rays of a pixel's samples traced as packets */
    bdpt_ctx bd;
    camera cam;
    sampler_desc sd;
    filter_desc filter;
    adaptive policy;
    film *film;
    int x0, y0;           /* crop offset */
    const int *tile_list; /* a farm part: the tiles to render (ntiles of them); NULL: all */
    uint32_t sample_base; /* a sample range: the index of a pixel's first sample */
    uint32_t *counts;     /* samples per pixel */
    uint8_t *done;        /* the pixel renders no more */
    uint32_t target;      /* the pass brings active pixels up to this many */
    volatile sig_atomic_t *stop;
    const char *settings; /* checkpoint settings text and scene hash, with o->checkpoint */
    uint64_t scene_hash;
    int ntiles; /* with tile_list: its length; else set by the passes */
    /* Kept by the passes. */
    int tiles_x;
    atomic_int next_tile;
    atomic_ullong samples_done; /* in this pass */
    atomic_ullong pixels_done;
    atomic_ullong rays, shadow_rays, zero_connections, paths;
    atomic_ullong length_hist[INTEGRATOR_LENGTH_BINS];
    atomic_int status;            /* SL_OK until a thread fails */
    struct passes_remote *remote; /* MPI ranks other than 0: each thread's sample and counters */
} passes_job;

/* Renders passes until every pixel is done, the time budget is spent or a
 * stop is requested, writing checkpoints to o->checkpoint on the way and at
 * the end. Starts from prev (a resumed render's counters, else zeros) and
 * fills out's samples, passes, times, threads, interruption and statistics. */
sl_status passes_run(passes_job *jb, const render_options *o, const checkpoint_counters *prev,
                     render_result *out);
/* The counters a checkpoint keeps. */
void passes_counters(const passes_job *jb, const render_result *out, checkpoint_counters *c);

#endif
