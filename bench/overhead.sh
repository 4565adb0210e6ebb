#!/usr/bin/env bash
# Overhead of shadow layers only (section 1 of bench/run.sh): N casters over --plain at
# equal spp, interleaved repeats, medians. Not a test: it never fails.
# usage: bench/overhead.sh [REPEATS]   (BENCH_QUICK=1 for smaller images)
cd "$(dirname "$0")/.."
BENCH_ONLY=1 BENCH_REPEATS=${1:-${BENCH_REPEATS:-}} BENCH_OUT=${BENCH_OUT:-/tmp/overhead.md} \
    exec bash bench/run.sh
