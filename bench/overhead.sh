#!/usr/bin/env bash
# Overhead of shadow layers: time with N casters over time with --plain at equal spp,
# measured interleaved in one run, median of REPEATS. Not a test: it never fails.
# usage: bench/overhead.sh [REPEATS] [WIDTH] [HEIGHT] [SPP]
set -u
cd "$(dirname "$0")/.."
scene=../shared/scenes/shadow-layers/shadow.pbrt
[ -f "$scene" ] || { echo "no $scene; nothing to measure"; exit 0; }
repeats=${1:-3}; w=${2:-720}; h=${3:-405}; spp=${4:-16}
bin=build/shadowlayers
out=$(mktemp -d)
configs=("--plain" "--casters Glass" "--casters Glass,Mirror" "--casters Glass,Mirror,Plastic")
declare -A times
for r in $(seq "$repeats"); do
    for i in "${!configs[@]}"; do
        t0=$(date +%s.%N)
        $bin render "$scene" ${configs[$i]} --width "$w" --height "$h" --spp "$spp" --threads 2 \
            --quiet --no-preview -o "$out/o.exr" || exit 0
        t1=$(date +%s.%N)
        times[$i]="${times[$i]:-} $(echo "$t1 - $t0" | bc -l)"
    done
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
base=$(echo "${times[0]}" | median)
printf "%-40s %10s %8s\n" "configuration ($w x $h, $spp spp, 2 threads)" "median s" "ratio"
for i in "${!configs[@]}"; do
    m=$(echo "${times[$i]}" | median)
    printf "%-40s %10.3f %8.3f\n" "${configs[$i]}" "$m" "$(echo "$m / $base" | bc -l)"
done
rm -rf "$out"
