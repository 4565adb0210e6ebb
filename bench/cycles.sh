#!/usr/bin/env bash
# bench section 8: shadowlayers against Blender Cycles 3.4 (Debian's blender)
# at equal error, on the shared Cornell box and bench/scenes/glossy.pbrt.
#
#   bash bench/cycles.sh              the section replaces "## 8." in docs/BENCHMARKS.md
#   bash bench/cycles.sh FRAG.md DIR  writes the section to FRAG.md, its plot into DIR
#                                     (bench/run.sh does this for BENCH_ONLY=8)
#
#   BENCH_QUICK=1      64x64, fewer samples (a check that everything runs)
#   CYCLES_REPEATS=N   repeats of the timed renders (default 3; 2 when quick)
#   CYCLES_SIZE=W      width and height of every render (default 160)
#   CYCLES_RSPP=N      spp of each reference (default 1024; 256 when quick)
#   CYCLES_LEVELS="A B" spp of the timed renders (default "4 16 64"; "4 16" when quick)
#   BENCH_BUILD=DIR    the build with shadowlayers and libslcore.a (default build)
#   BENCH_KEEP=1       keep the renders in /tmp/slcycles.*
#
# Per scene: (a) two references of each renderer (two seeds); (b) the means of
# the two renderers' references must agree within 1% per channel, else the
# scene's timing is skipped and the section says so; (c) renders at a few spp
# levels, both renderers in turn, per repeat; (d) their MSE against their own
# renderer's references (the references' own variance subtracted), over all
# pixels and without the pixels next to light edges; (e) efficiency
# 1 / (MSE x time) and its ratio ours / Cycles. Times: ours is --stats
# "seconds" (the render, without parsing and BVH build); Cycles' is measured
# inside Blender around bpy.ops.render.render() after a warm-up render with
# persistent data (so without Blender's start, the scene sync and the BVH
# build). Benchmarks are not tests: this script exits 0 unless misused.
set -u
cd "$(dirname "$0")/.."
QUICK=${BENCH_QUICK:-0}
BUILD=${BENCH_BUILD:-build}
BIN=$BUILD/shadowlayers
FRAG=${1:-}
PLOTDIR=${2:-docs}
REPORT=${BENCH_OUT:-docs/BENCHMARKS.md}
if [ "$QUICK" = 1 ]; then
    REP=${CYCLES_REPEATS:-2} SIZE=${CYCLES_SIZE:-64} RSPP=256 LEVELS="4 16"
else
    REP=${CYCLES_REPEATS:-3} SIZE=${CYCLES_SIZE:-160} RSPP=1024 LEVELS="4 16 64"
fi
RSPP=${CYCLES_RSPP:-$RSPP}
LEVELS=${CYCLES_LEVELS:-$LEVELS}
SCRIPT=bench/cycles/pbrt_to_blender.py
WORK=$(mktemp -d /tmp/slcycles.XXXXXX)
[ -n "${BENCH_KEEP:-}" ] && echo "bench 8: keeping $WORK" >&2 || trap 'rm -rf "$WORK"' EXIT
MD=$WORK/section.md
: >"$MD"
md() { printf '%s\n' "$*" >>"$MD"; }
say() { printf '%s\n' "$*" >&2; }
median() { sort -g | awk '{ a[NR] = $1 } END { if (NR) print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2) }'; }
mean() { awk '{ s += $1; n++ } END { if (n) printf "%.6g\n", s / n }'; }

# Puts the section into the report: replaces "## 8." up to the next "## "
# heading, or goes before "## Notes" (or at the end) when there is none.
splice() {
    local frag=$1 out=$2 tmp
    tmp=$(mktemp "$out.XXXXXX")
    if [ ! -f "$out" ]; then
        cp "$frag" "$out"
        return
    fi
    awk -v frag="$frag" '
        function put() { while ((getline l < frag) > 0) print l; done = 1 }
        /^## 8\./ { put(); skip = 1; next }
        /^## / && skip { skip = 0 }
        /^## Notes/ && !done { put() }
        !skip { print }
        END { if (!done) put() }' "$out" >"$tmp" && mv "$tmp" "$out"
}

finish() {
    if [ -n "$FRAG" ]; then
        cp "$MD" "$FRAG"
    else
        splice "$MD" "$REPORT"
        say "bench 8: section 8 of $REPORT updated"
    fi
    exit 0
}

md "## 8. Against Blender Cycles at equal error"
md ""
if ! command -v blender >/dev/null; then
    md "(blender is absent: not measured; \`make deps-compositors\` installs it.)"
    md ""
    finish
fi
if [ ! -x "$BIN" ]; then
    md "($BIN is absent: not measured.)"
    md ""
    finish
fi
CMP=$WORK/cyclescmp
if ! gcc -std=c17 -O2 -Isrc bench/cyclescmp.c "$BUILD/libslcore.a" -lembree3 -lOpenEXRCore-3_1 \
    -lpng -lz -lmpi -lpthread -lm -o "$CMP" 2>"$WORK/cmp.log"; then
    md "(bench/cyclescmp.c did not build: $(head -1 "$WORK/cmp.log"))"
    md ""
    finish
fi
LOAD0=$(cut -d' ' -f1-3 /proc/loadavg)
T0=$(date +%s)
BVER=$(blender --version 2>/dev/null | head -1)

# One Blender session: renders "SPP:SEED:OUT" jobs; appends "spp seed seconds"
# lines to $3. Returns non-zero when Blender or the mapping failed.
cycles_run() {
    local scene=$1 log=$2 times=$3
    shift 3
    local jobs=() j
    for j in "$@"; do jobs+=(--render "$j"); done
    blender -b --factory-startup --python "$SCRIPT" -- "$scene" --width "$SIZE" --height "$SIZE" \
        --threads 2 --filter box "${jobs[@]}" >"$log" 2>&1 </dev/null
    local st=$?
    grep '^CYCLES_RENDER' "$log" | awk '{ print $2, $3, $4, $5 }' >>"$times"
    [ "$st" = 0 ] && [ "$(grep -c '^CYCLES_RENDER' "$log")" = "$#" ]
}

# ours SCENE SPP SEED OUT: renders and prints its --stats seconds and the
# process's CPU seconds (user + system; parsing and BVH build are included
# but take milliseconds for these scenes).
ours() {
    local cpu=0
    if [ -x /usr/bin/time ]; then
        /usr/bin/time -f "%U %S" -o "$4.cpu" "$BIN" render "$1" --plain --width "$SIZE" \
            --height "$SIZE" --spp "$2" --seed "$3" --threads 2 --quiet --no-preview -o "$4" \
            --stats "$4.json" 2>"$4.log" || return 1
        cpu=$(awk '{ print $1 + $2 }' "$4.cpu")
    else
        "$BIN" render "$1" --plain --width "$SIZE" --height "$SIZE" --spp "$2" --seed "$3" \
            --threads 2 --quiet --no-preview -o "$4" --stats "$4.json" 2>"$4.log" || return 1
    fi
    echo "$(sed -n 's/^ *"seconds": *\([-0-9.eE+]*\).*/\1/p' "$4.json") $cpu"
}

: >"$WORK/plot.dat"
: >"$WORK/summary"
md "Blender: ${BVER:-unknown}; Cycles on the CPU, 2 threads, max bounces = maxdepth - 1 (Cycles"
md "counts bounces after the first hit: checked against ours at maxdepth 1 and 2), no clamping,"
md "no adaptive sampling, no denoising, no glossy filter, light threshold 0, box filter of one"
md "pixel, its default sampler (PMJ); shadowlayers \`--plain\`, 2 threads, the scene's sampler."
md "The scene is rebuilt in Blender from the .pbrt file by \`$SCRIPT\` (the Cornell box with its"
md "triangle filter replaced by box for both renderers). ${SIZE}x${SIZE} pixels; references"
md "2 x $RSPP spp per renderer; $REP repeats of each timed render, in turn; MSE is the mean over"
md "the repeats, time the median. MSE is against the renderer's own references (so a"
md "difference in the converged images, e.g. Cycles' Fresnel approximations, is not counted"
md "as noise), minus the references' own variance. **No edge**: without the pixels next to"
md "a light edge: a 3x3 neighbourhood in which the emitters seen directly (a maxdepth 0"
md "render of ours) are not constant. Efficiency = 1 / (MSE x seconds); the ratio is ours"
md "over Cycles' at the same spp. Times: ours is \`--stats\` seconds (no parsing, no BVH"
md "build), Cycles' is bpy.ops.render.render() alone after a warm-up render (persistent"
md "data: no Blender start, scene sync or BVH build)."
md ""
TABLE=$WORK/table.md
: >"$TABLE"

for sc in cornell glossy; do
    if [ "$sc" = cornell ]; then
        src=../shared/scenes/cornell-box/scene.pbrt
        label="cornell-box/scene.pbrt"
    else
        src=bench/scenes/glossy.pbrt
        label="bench/scenes/glossy.pbrt"
    fi
    if [ ! -f "$src" ]; then
        md "($src is absent: $sc not measured.)"
        md ""
        continue
    fi
    d=$WORK/$sc
    mkdir -p "$d"
    scene=$d/scene.pbrt
    sed 's/^PixelFilter.*/PixelFilter "box"/' "$src" >"$scene"
    sed 's/^Integrator.*/Integrator "path" "integer maxdepth" [ 0 ]/' "$scene" >"$d/emit.pbrt"
    say "bench 8: $sc: emitters, references (2 x $RSPP spp each renderer)"
    ours "$d/emit.pbrt" 64 1 "$d/emit.exr" >/dev/null || {
        md "($sc: the emission-only render failed: $(tail -1 "$d/emit.exr.log"))"
        md ""
        continue
    }
    ok=1
    for s in 1 2; do
        ours "$scene" $RSPP $((1000 + s)) "$d/ref_o$s.exr" >"$d/ref_o$s.t" || ok=0
    done
    cycles_run "$scene" "$d/ref.log" "$d/ref_c.t" "$RSPP:1001:$d/ref_c1.exr" \
        "$RSPP:1002:$d/ref_c2.exr" || ok=0
    if [ "$ok" = 0 ]; then
        md "($sc: a reference render failed: $(grep -m1 -i 'error\|pbrt_to_blender' "$d/ref.log"))"
        md ""
        continue
    fi
    mo=$("$CMP" mean "$d/ref_o1.exr" "$d/ref_o2.exr")
    mc=$("$CMP" mean "$d/ref_c1.exr" "$d/ref_c2.exr")
    agree=$(awk -v a="$mo" -v b="$mc" 'BEGIN { split(a, x, " "); split(b, y, " "); w = 0
        for (c = 2; c <= 4; c++) { r = (y[c] - x[c]) / x[c]; if (r < 0) r = -r; if (r > w) w = r }
        printf "%.4f", 100 * w }')
    echo "$sc agree $agree $mo | $mc" >>"$WORK/summary"
    md "**$label**: reference means (R G B) ours $(echo "$mo" | cut -d' ' -f2-4), Cycles"
    md "$(echo "$mc" | cut -d' ' -f2-4): largest difference $agree% of ours per channel"
    if awk -v a="$agree" 'BEGIN { exit !(a > 1.0) }'; then
        md "(**above 1%: the mapping disagrees; not timed**)."
        md ""
        continue
    fi
    md "(within 1%)."
    md ""
    : >"$d/times_c"
    : >"$d/err"
    for r in $(seq "$REP"); do
        say "bench 8: $sc: repeat $r of $REP (spp $LEVELS)"
        jobs=()
        for n in $LEVELS; do jobs+=("$n:$r:$d/c_${n}_$r.exr"); done
        cycles_run "$scene" "$d/c_$r.log" "$d/times_c" "${jobs[@]}" ||
            say "bench 8: cycles failed: $(tail -2 "$d/c_$r.log")"
        for n in $LEVELS; do
            t=$(ours "$scene" "$n" "$r" "$d/o_${n}_$r.exr") || { say "bench 8: ours failed"; continue; }
            echo "o $n $r $t" >>"$d/err.t"
        done
        for n in $LEVELS; do
            for who in o c; do
                [ -f "$d/${who}_${n}_$r.exr" ] || continue
                e=$("$CMP" err "$d/${who}_${n}_$r.exr" "$d/ref_${who}1.exr" "$d/ref_${who}2.exr" \
                    "$d/emit.exr") || continue
                echo "$who $n $r $(echo "$e" | awk '{ print $2, $4, $6 }')" >>"$d/err"
            done
        done
    done
    awk '{ print "c", $1, $2, $3, $4 }' "$d/times_c" >>"$d/err.t"
    edges=$(awk 'NR == 1 { print $6 }' "$d/err")
    for n in $LEVELS; do
        to=$(awk -v n="$n" '$1 == "o" && $2 == n { print $4 }' "$d/err.t" | median)
        tc=$(awk -v n="$n" '$1 == "c" && $2 == n { print $4 }' "$d/err.t" | median)
        eo=$(awk -v n="$n" '$1 == "o" && $2 == n { print $4 }' "$d/err" | mean)
        ec=$(awk -v n="$n" '$1 == "c" && $2 == n { print $4 }' "$d/err" | mean)
        no=$(awk -v n="$n" '$1 == "o" && $2 == n { print $5 }' "$d/err" | mean)
        nc=$(awk -v n="$n" '$1 == "c" && $2 == n { print $5 }' "$d/err" | mean)
        po=$(awk -v n="$n" '$1 == "o" && $2 == n { print $5 }' "$d/err.t" | median)
        pc=$(awk -v n="$n" '$1 == "c" && $2 == n { print $5 }' "$d/err.t" | median)
        awk -v sc="$label" -v n="$n" -v to="${to:-0}" -v tc="${tc:-0}" -v eo="${eo:-0}" \
            -v ec="${ec:-0}" -v no="${no:-0}" -v nc="${nc:-0}" -v po="${po:-0}" -v pc="${pc:-0}" \
            -v px=$((SIZE * SIZE)) 'BEGIN {
            ok = (to > 0 && tc > 0 && eo > 0 && ec > 0 && no > 0 && nc > 0)
            r = ok ? (ec * tc) / (eo * to) : 0; rn = ok ? (nc * tc) / (no * to) : 0
            rp = (ok && po > 0 && pc > 0) ? (nc * pc) / (no * po) : 0
            printf "| %s | %d | %.3f / %.3f | %.3f / %.3f | %.3g / %.3g | %.3g / %.3g | %.3g / %.3g | %.2f | %.2f | %.2f | %.2f |\n",
                sc, n, to, tc, po, pc, px * n / to / 1e6, px * n / tc / 1e6, eo, ec, no, nc, ec / eo, r, rn, rp
        }' >>"$TABLE"
        echo "$sc $n $to $tc $eo $ec $no $nc ${po:-0} ${pc:-0}" >>"$WORK/plot.dat"
    done
    echo "$sc edges $edges" >>"$WORK/summary"
done

if [ -s "$TABLE" ]; then
    md "| scene | spp | seconds ours / Cycles | CPU seconds ours / Cycles | M samples/s ours / Cycles | MSE ours / Cycles | MSE no edge ours / Cycles | MSE Cycles / ours | efficiency ours / Cycles | same, no edge | same, no edge, by CPU time |"
    md "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    cat "$TABLE" >>"$MD"
    md ""
    md "Efficiency goal (issue 17): at least 2x Cycles' on both scenes. Per scene, the median"
    md "over the spp levels:"
    md ""
    md "| scene | light-edge pixels | samples/s ours / Cycles | MSE at equal spp Cycles / ours, all / no edge | efficiency ours / Cycles, all pixels | no edge | no edge, by CPU time | goal 2x |"
    md "|---|---:|---:|---:|---:|---:|---:|---|"
    for sc in cornell glossy; do
        [ "$sc" = cornell ] && label="cornell-box/scene.pbrt" || label="bench/scenes/glossy.pbrt"
        grep -q "^$sc " "$WORK/plot.dat" || continue
        ra=$(awk -v s="$sc" '$1 == s && $3 > 0 && $4 > 0 && $5 > 0 { print ($6 * $4) / ($5 * $3) }' "$WORK/plot.dat" | median)
        rn=$(awk -v s="$sc" '$1 == s && $3 > 0 && $4 > 0 && $7 > 0 { print ($8 * $4) / ($7 * $3) }' "$WORK/plot.dat" | median)
        ed=$(awk -v s="$sc" '$1 == s && $2 == "edges" { print $3 }' "$WORK/summary")
        sp=$(awk -v s="$sc" '$1 == s && $3 > 0 { print $4 / $3 }' "$WORK/plot.dat" | median)
        qa=$(awk -v s="$sc" '$1 == s && $5 > 0 { print $6 / $5 }' "$WORK/plot.dat" | median)
        qn=$(awk -v s="$sc" '$1 == s && $7 > 0 { print $8 / $7 }' "$WORK/plot.dat" | median)
        rc=$(awk -v s="$sc" '$1 == s && $9 > 0 && $10 > 0 && $7 > 0 { print ($8 * $10) / ($7 * $9) }' "$WORK/plot.dat" | median)
        verdict=$(awk -v a="${ra:-0}" -v b="${rn:-0}" 'BEGIN {
            m = a < b ? a : b
            if (m >= 2) print "met"; else printf "**missed**: the lower, %.2f, is %.0f%% of 2", m, 50 * m }')
        md "| $label | ${ed:-?} of $((SIZE * SIZE)) | $(printf %.2f "${sp:-0}") | $(printf %.2f "${qa:-0}") / $(printf %.2f "${qn:-0}") | $(printf %.2f "${ra:-0}") | $(printf %.2f "${rn:-0}") | $(printf %.2f "${rc:-0}") | $verdict |"
        # bench/run.sh's table of issue 17's goals, when it asks for it
        [ -n "${BENCH_GOALS:-}" ] && printf '1%s | efficiency >= 2x Cycles, %s (all pixels / no light edges) | %.2f / %.2f (no edge by CPU time %.2f) | %s |\n' \
            "$sc" "$label" "${ra:-0}" "${rn:-0}" "${rc:-0}" "${verdict%%:*}" >>"$BENCH_GOALS"
    done
    md ""
    md "The verdict takes wall-clock render time. CPU time (ours: the process's user + system"
    md "time; Cycles: Blender's process time over the render, all threads) is less disturbed by"
    md "other load on the machine; its column is a cross-check."
    md ""
    md "Where the efficiency comes from: efficiency ours / Cycles = (samples/s ours / Cycles) x"
    md "(MSE at equal spp Cycles / ours); both factors are in the table (medians over the spp"
    md "levels). The light-edge pixels weigh most at few spp: there a pixel's error is mostly"
    md "where its samples land on the emitter's outline, which the scene's sobol sampler"
    md "stratifies (Cycles' PMJ does as well, but its error there is higher at these spp)."
    md "Cycles 3.4 picks an emitting triangle in proportion to its area (its light"
    md "distribution, \`LightManager::device_update_distribution\`: no light tree before 3.5),"
    md "shadowlayers a light in proportion to its power: on glossy.pbrt, whose large dim"
    md "ceiling panel has 82% of the emitting area but about 45% of the power, Cycles spends most"
    md "shadow rays on the dim panel; in the Cornell box (one light) the two choose alike."
    md "Material mapping: matte is exact (Diffuse BSDF, Lambert); plastic is Lambert plus GGX"
    md "with Ks times Cycles' Fresnel node at IOR 1/1.5 (pbrt-v3's FresnelDielectric(1.5, 1),"
    md "total reflection past 41.8 degrees; Cycles takes the angle to the shading normal, pbrt"
    md "the half vector's); metal is the Principled BSDF, metallic 1, GGX, base colour the"
    md "normal-incidence reflectance from eta and k (Cycles 3.4 has no conductor Fresnel);"
    md "roughness sqrt(alpha); spheres are 128 x 64 UV meshes with the exact normals. These"
    md "approximations are why glossy.pbrt's means differ by more than the Cornell box's."
    md ""
    if command -v gnuplot >/dev/null; then
        gnuplot <<EOF 2>>"$WORK/gp.log" && md "![cycles](bench-cycles.png)" && md ""
set terminal pngcairo size 1100,440 font ',10'
set output '$PLOTDIR/bench-cycles.png'
set multiplot layout 1,2 title 'Error against render time: shadowlayers and Cycles 3.4 (${SIZE}x${SIZE}, 2 threads)'
set xlabel 'render seconds'; set ylabel 'MSE against own reference'
set logscale xy; set grid; set key bottom left; set format y '10^{%L}'
set title 'all pixels'
plot '< grep cornell $WORK/plot.dat' u 3:5 w lp lc rgb '#3b6fb6' pt 7 t 'Cornell box, shadowlayers', \
     '' u 4:6 w lp lc rgb '#e07b39' pt 7 t 'Cornell box, Cycles', \
     '< grep glossy $WORK/plot.dat' u 3:5 w lp dt 2 lc rgb '#3b6fb6' pt 5 t 'glossy.pbrt, shadowlayers', \
     '' u 4:6 w lp dt 2 lc rgb '#e07b39' pt 5 t 'glossy.pbrt, Cycles'
set title 'without the pixels next to light edges'
plot '< grep cornell $WORK/plot.dat' u 3:7 w lp lc rgb '#3b6fb6' pt 7 t 'Cornell box, shadowlayers', \
     '' u 4:8 w lp lc rgb '#e07b39' pt 7 t 'Cornell box, Cycles', \
     '< grep glossy $WORK/plot.dat' u 3:7 w lp dt 2 lc rgb '#3b6fb6' pt 5 t 'glossy.pbrt, shadowlayers', \
     '' u 4:8 w lp dt 2 lc rgb '#e07b39' pt 5 t 'glossy.pbrt, Cycles'
unset multiplot
EOF
    fi
fi
md "Load average at the start / end of this section: $LOAD0 / $(cut -d' ' -f1-3 /proc/loadavg);"
md "$(($(date +%s) - T0)) s; $(date -u '+%Y-%m-%d %H:%M UTC')."
md ""
finish
