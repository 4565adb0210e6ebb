#!/usr/bin/env bash
# make fuzz: builds the libFuzzer targets of fuzz/ with clang into build-fuzz/
# and runs each for FUZZ_SECONDS (default 60) with seed FUZZ_SEED (default 1),
# one after the other. Seeds: fuzz/seeds/<target>, the regression inputs
# tests/fuzz-regressions/<target>, and small files of ../shared and tests/
# (copied into build-fuzz/seeds at run time, never into the repository). New
# corpus entries go to build-fuzz/corpus/<target>, a crash to
# build-fuzz/artifacts/<target>/ (then the step fails: add the input to
# tests/fuzz-regressions/<target>/ once fixed). FUZZ_TARGETS limits the list.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${FUZZ_SECONDS:-60}
seed=${FUZZ_SEED:-1}
shared=${SL_SHARED_DIR:-../shared}
jobs=${JOBS:-2}

# clang warns where gcc does not (-Wdouble-promotion on initialisers): the
# release build (gcc) is the one that keeps warnings errors.
CC=clang cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSL_FUZZ=ON -DSL_WERROR=OFF >/dev/null
if ! cmake --build build-fuzz -j "$jobs" >build-fuzz/build.log 2>&1; then
    grep -E 'error' -A3 build-fuzz/build.log | head -40
    exit 1
fi

targets=${FUZZ_TARGETS:-$(ls fuzz/fuzz_*.c | sed 's|fuzz/fuzz_||; s|\.c$||')}

# Small files of a kind from the shared scenes and the tests, as seeds.
gather() { # target, find arguments...
    local t=$1 dir=build-fuzz/seeds/$1
    shift
    rm -rf "$dir" && mkdir -p "$dir"
    for root in "$shared/scenes" tests/scenes; do
        [ -d "$root" ] || continue
        find "$root" -type f -size -64k "$@" -exec cp {} "$dir"/ \; 2>/dev/null || true
    done
}
gather scene -name '*.pbrt'
gather render -name '*.pbrt'
gather ply -name '*.ply'
gather png -name '*.png'
gather exr -name '*.exr'

fail=0
summary=""
for t in $targets; do
    corpus=build-fuzz/corpus/$t
    art=build-fuzz/artifacts/$t
    mkdir -p "$corpus" "$art" build-fuzz/logs
    dict=()
    extra=()
    case $t in scene | render) dict=(-dict=fuzz/pbrt.dict) ;; esac
    [ "$t" = render ] && extra=(fuzz/seeds/scene)
    # libFuzzer stops at a corpus directory that does not exist.
    dirs=()
    for d in fuzz/seeds/$t tests/fuzz-regressions/$t build-fuzz/seeds/$t "${extra[@]}"; do
        [ -d "$d" ] && dirs+=("$d")
    done
    log=build-fuzz/logs/$t.log
    echo "fuzz $t: ${secs}s, seed $seed"
    set +e
    nice -n 10 build-fuzz/fuzz_$t -seed="$seed" -max_total_time="$secs" -timeout=20 \
        -rss_limit_mb=2048 -max_len=65536 -close_fd_mask=3 -print_final_stats=1 \
        -artifact_prefix="$art/" "${dict[@]}" "$corpus" "${dirs[@]}" >"$log" 2>&1
    rc=$?
    set -e
    last=$(grep -E '^#[0-9]+' "$log" | tail -1 | sed 's/ *exec\/s.*//')
    runs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
    summary="$summary$(printf '%-11s %s, %s runs' "$t" "$last" "${runs:-?}")\n"
    if [ $rc -ne 0 ]; then
        echo "fuzz $t FAILED (status $rc); the input is in $art/, the log in $log:"
        grep -E 'ERROR|SUMMARY|Test unit written|==[0-9]+==' "$log" | head -20
        fail=1
    fi
done
printf "%b" "$summary"
exit $fail
