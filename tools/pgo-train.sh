#!/bin/sh
# pgo-train.sh BINARY PROFILE_DIR: the training runs of profile-guided
# optimisation (make build). BINARY is the instrumented build's; its counts go
# to PROFILE_DIR, emptied first so that they describe this code only. The runs
# cover the integrators, layers, media and adaptive sampling on the project's
# own scenes, small and on one thread (the counts are then the same on every
# run). The benchmark scenes (bench/, ../shared) are deliberately not in the
# training set, so that bench/ measures the gain on scenes it was not tuned on.
set -eu
bin=$1
profile=$2
root=$(cd "$(dirname "$0")/.." && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
rm -rf "$profile"
mkdir -p "$profile"
run() {
    "$bin" render "$@" --threads 1 --quiet --no-preview -o "$out/train.exr" >/dev/null
}
demo=$root/scenes/demo.pbrt
run "$demo" --width 160 --height 90 --spp 16
# 32 spp: the passes reach full runs of 16 samples (camera-ray packets).
run "$demo" --width 192 --height 108 --spp 32 --plain
run "$demo" --width 96 --height 54 --spp 4 --integrator bdpt
run "$demo" --width 96 --height 54 --target-noise 0.05 --min-spp 4 --max-spp 32 --plain
run "$root/scenes/fog.pbrt" --width 96 --height 54 --spp 4
# The demo with the Halton sampler (pbrt-v3's default, and the paper scene's),
# so that its draws are laid out as common code too.
sed 's/^Sampler "sobol"/Sampler "halton"/' "$demo" >"$out/halton.pbrt"
grep -q '^Sampler "halton"' "$out/halton.pbrt"
run "$out/halton.pbrt" --width 128 --height 72 --spp 16 --plain
run "$root/tests/scenes/casters_splits.pbrt" --width 64 --height 64 --spp 4 --split-lights --split-direct
