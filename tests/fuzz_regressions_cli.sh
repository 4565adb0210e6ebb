#!/usr/bin/env bash
# The commands on every fuzz regression input and seed: `render FILE`,
# `info FILE`, `composite FILE -o ...`, `merge FILE -o ...` and `render tiny.pbrt --resume FILE`
# must end within a time limit, never by a signal, and when they fail, say
# which file (and, for a scene rendered, the line: file:line:col). Usage: fuzz_regressions_cli.sh BINARY SOURCE_DIR
set -u
bin=$1
src=$2
limit=${SL_FUZZ_CLI_TIMEOUT:-60}
tmp=$(mktemp -d /tmp/sl_fuzzcli.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
cat >"$tmp/tiny.pbrt" <<'SCENE'
Film "image" "integer xresolution" 3 "integer yresolution" 2
Sampler "random" "integer pixelsamples" 1
Camera "perspective"
WorldBegin
LightSource "point" "point from" [0 0 -2] "rgb I" [1 1 1]
Shape "sphere"
SCENE
fail=0
runs=0
check() { # file, command...
    local f=$1
    shift
    timeout -s KILL "$limit" "$bin" "$@" >"$tmp/out" 2>"$tmp/err"
    local rc=$?
    runs=$((runs + 1))
    if [ $rc -ge 124 ]; then
        echo "FAIL: shadowlayers $* ended with status $rc (signal or time limit)"
        fail=1
    elif [ $rc -ne 0 ] && ! grep -qF "$f" "$tmp/err"; then
        echo "FAIL: shadowlayers $* failed (status $rc) without naming $f:"
        head -5 "$tmp/err"
        fail=1
    elif [ $rc -ne 0 ] && [ "$1" = render ] && [ "$2" = "$f" ] && [ "${f%.pbrt}" != "$f" ] &&
        ! grep -qE "^$(printf '%s' "$f" | sed 's/[].[*^$\/]/\\&/g'):[0-9]+:[0-9]+: " "$tmp/err"; then
        echo "FAIL: shadowlayers $* failed (status $rc) without the line in $f:"
        head -5 "$tmp/err"
        fail=1
    fi
}
for f in "$src"/tests/fuzz-regressions/*/* "$src"/fuzz/seeds/*/*; do
    [ -f "$f" ] || continue
    check "$f" render "$f" -o "$tmp/r.exr" --spp 1 --width 3 --height 2 --threads 1 --quiet \
        --no-preview
    check "$f" info "$f"
    check "$f" composite "$f" -o "$tmp/c.exr"
    check "$f" merge "$f" -o "$tmp/m.exr" --no-preview --quiet
    check "$f" render "$tmp/tiny.pbrt" --resume "$f" -o "$tmp/t.exr" --threads 1 --quiet \
        --no-preview
done
echo "fuzz_regressions_cli: $runs runs, $([ $fail = 0 ] && echo ok || echo FAILED)"
exit $fail
