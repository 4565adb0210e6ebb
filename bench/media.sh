#!/usr/bin/env bash
# Participating media: time and error of scenes/fog.pbrt at equal spp against the same
# scene without its media (the media:begin..media:end parts deleted), and the overhead of
# shadow layers with a medium caster over --plain. Interleaved repeats, medians of the
# per-repeat ratios. Not a test: it always exits 0.
# usage: bench/media.sh   (BENCH_QUICK=1: smaller; BENCH_OUT=FILE, default docs/BENCHMARKS-media.md)
set -u
cd "$(dirname "$0")/.."
QUICK=${BENCH_QUICK:-0}
BUILD=${BENCH_BUILD:-build}
BIN=$BUILD/shadowlayers
OUT=${BENCH_OUT:-docs/BENCHMARKS-media.md}
if [ "$QUICK" = 1 ]; then W=120 SPP=8 REFSPP=128 REPEATS=2; else W=160 SPP=16 REFSPP=256 REPEATS=3; fi
[ -x "$BIN" ] || { echo "bench/media: no $BIN (make build first)" >&2; exit 0; }
WORK=$(mktemp -d /tmp/slmedia.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
gcc -std=c17 -O2 -Isrc bench/exrmse.c "$BUILD/libslcore.a" -lembree3 -lOpenEXRCore-3_1 -lpng -lz \
    -lpthread -lm -o "$WORK/exrmse" 2>/dev/null || { echo "bench/media: no exrmse" >&2; exit 0; }
cp scenes/fog.pbrt "$WORK/fog.pbrt"
sed '/# media:begin/,/# media:end/d' scenes/fog.pbrt >"$WORK/nomedia.pbrt"

# run TAG SCENE SPP SEED ARGS...: prints the wall seconds
run() {
    local tag=$1 sc=$2 spp=$3 seed=$4
    shift 4
    local t0 t1
    t0=$(date +%s.%N)
    "$BIN" render "$WORK/$sc.pbrt" -o "$WORK/$tag.exr" --spp "$spp" --width "$W" --seed "$seed" \
        --quiet --no-preview "$@" >"$WORK/$tag.log" 2>&1 || echo "bench/media: $tag failed" >&2
    t1=$(date +%s.%N)
    awk -v a="$t1" -v b="$t0" 'BEGIN { print a - b }'
}
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }

echo "bench/media: references at $REFSPP spp" >&2
run ref_fog fog "$REFSPP" 1001 --plain >/dev/null
run ref_nomedia nomedia "$REFSPP" 1001 --plain >/dev/null
: >"$WORK/r"
for rep in $(seq "$REPEATS"); do
    echo "bench/media: repeat $rep/$REPEATS" >&2
    tf=$(run fog fog "$SPP" "$rep" --plain)
    tn=$(run nomedia nomedia "$SPP" "$rep" --plain)
    tl=$(run layers fog "$SPP" "$rep" --casters Smoke)
    tb=$(run both fog "$SPP" "$rep" --casters Ball,Smoke)
    ef=$("$WORK/exrmse" "$WORK/fog.exr" "$WORK/ref_fog.exr" | awk '{print $6}')
    en=$("$WORK/exrmse" "$WORK/nomedia.exr" "$WORK/ref_nomedia.exr" | awk '{print $6}')
    el=$("$WORK/exrmse" "$WORK/layers.exr" "$WORK/ref_fog.exr" | awk '{print $6}')
    echo "$tf $tn $tl $tb $ef $en $el" >>"$WORK/r"
done
col() { awk -v c="$1" '{print $c}' "$WORK/r" | median; }
ratio() { awk -v a="$1" -v b="$2" '{print $a / $b}' "$WORK/r" | median; }
{
    echo "# Participating media (bench/media.sh)"
    echo
    echo "scenes/fog.pbrt at ${W} pixels wide, $SPP spp, $REPEATS interleaved repeats (medians);"
    echo "errors are relative MSE (MSE / mean^2) against $REFSPP-spp references of the same scene."
    echo "Machine load at the start: $(cut -d' ' -f1-3 /proc/loadavg) (2 cores shared)."
    echo
    echo "| configuration | seconds | relative MSE |"
    echo "|---|---|---|"
    echo "| fog, --plain | $(col 1) | $(col 5) |"
    echo "| without media, --plain | $(col 2) | $(col 6) |"
    echo "| fog, layers (caster Smoke) | $(col 3) | I: $(col 7) |"
    echo "| fog, layers (casters Ball, Smoke) | $(col 4) | |"
    echo
    echo "- time with media / without: $(ratio 1 2)"
    echo "- layers with a medium caster / --plain, equal spp: $(ratio 3 1)"
    echo "- layers with a medium and a surface caster / --plain: $(ratio 4 1)"
} >"$OUT"
cat "$OUT"
exit 0
