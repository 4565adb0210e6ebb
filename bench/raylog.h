/* raylog: the file format of recorded Embree queries (bench/raylog.c writes
 * it, `embree_raw --replay` reads it).
 *
 * A header, then per query one record (a packet query: one per valid lane)
 * followed by its context-filter decisions (single-ray queries only), one
 * byte each (1 kept, 0 passed through), in the order Embree
 * asked for them; a replay that gives the same answers in the same order
 * takes the same traversal. */
#ifndef SL_BENCH_RAYLOG_H
#define SL_BENCH_RAYLOG_H

#include <stdint.h>

#define RAYLOG_MAGIC 0x31474c52u  /* "RLG1" */
#define RAYLOG_NO_HIT 0xffffffffu /* geom_out of a miss: Embree's RTC_INVALID_GEOMETRY_ID */

enum {
    RAYLOG_ANY = 1,         /* rtcOccluded1; else rtcIntersect1 (or a packet's lane) */
    RAYLOG_FILTER = 2,      /* the query's context had a filter */
    RAYLOG_PACKET = 4,      /* a lane of rtcIntersect4/8/16: the valid lanes are */
    RAYLOG_LANES_SHIFT = 3, /* consecutive records, bits 3..7 their count */
    RAYLOG_LANES_MASK = 0x1f,
    RAYLOG_SCENE_SHIFT = 8 /* bits 8..: the scene, in rtcNewScene order from 0 */
};

typedef struct raylog_header {
    uint32_t magic, record_size;
} raylog_header;

typedef struct raylog_rec {
    float org[3], dir[3], tnear, tfar; /* as the query was asked */
    uint32_t flags;
    uint32_t ndecisions; /* filter decisions that follow the record */
    float t_out;         /* tfar after the query: the hit's t, -inf if occluded */
    uint32_t prim_out;   /* closest: the hit's primID */
    uint32_t geom_out;   /* closest: geomID, RAYLOG_NO_HIT for a miss */
    uint32_t inst_out;   /* closest: instID[0] */
} raylog_rec;

#endif
