#!/usr/bin/env bash
# make bench: the performance tables, side by side, into docs/BENCHMARKS.md (+ PNG plots).
#
# Every ratio compares two configurations measured in this run, interleaved
# (one repeat runs every configuration once, in turn), over REPEATS repeats;
# a ratio is the median of the per-repeat ratios. Benchmarks are not tests:
# this script always exits 0.
#
#   BENCH_QUICK=1   smaller images, fewer samples and repeats (about 2 minutes)
#   BENCH_REPEATS=N repeats (default 5; 3 when quick)
#   BENCH_BUILD=DIR the build directory with shadowlayers and libslcore.a (default build)
#   BENCH_OUT=FILE  the report (default docs/BENCHMARKS.md)
#   BENCH_ONLY="1 3" run only these sections (1 overhead, 2 naive, 3 rays, 4 memory,
#                   5 adaptive sampling, 6 bdpt against path, 7 MPI, 8 against Cycles:
#                   bench/cycles.sh, which also runs on its own)
set -u
cd "$(dirname "$0")/.."
QUICK=${BENCH_QUICK:-0}
if [ "$QUICK" = 1 ]; then REPEATS=${BENCH_REPEATS:-3}; else REPEATS=${BENCH_REPEATS:-5}; fi
BUILD=${BENCH_BUILD:-build}
BIN=$BUILD/shadowlayers
REPORT=${BENCH_OUT:-docs/BENCHMARKS.md}
ONLY=${BENCH_ONLY:-1 2 3 4 5 6 7 8}
PLOTDIR=$(dirname "$REPORT")
mkdir -p "$PLOTDIR"
SCENES=../shared/scenes
WORK=$(mktemp -d /tmp/slbench.XXXXXX)
[ -n "${BENCH_KEEP:-}" ] && echo "bench: keeping $WORK" >&2 || trap 'rm -rf "$WORK"' EXIT
T0=$(date +%s)
LOAD0=$(cut -d' ' -f1-3 /proc/loadavg)

say() { printf '%s\n' "$*" >&2; }
want() { case " $ONLY " in *" $1 "*) return 0 ;; esac; return 1; }

if [ ! -x "$BIN" ]; then
    say "bench: no $BIN (run make build first); nothing measured"
    exit 0
fi

# ---- tools: /usr/bin/time for peak RSS, gnuplot for the plots ----
apt_install() {
    [ "$(id -u)" = 0 ] || return 1
    command -v apt-get >/dev/null || return 1
    if [ -z "${APT_UPDATED:-}" ]; then
        apt-get update -qq >/dev/null 2>&1
        APT_UPDATED=1
    fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" \
        >/dev/null 2>&1
}
[ -x /usr/bin/time ] || apt_install time || say "bench: no /usr/bin/time; peak memory not measured"
command -v gnuplot >/dev/null || apt_install gnuplot-nox ||
    say "bench: no gnuplot (install gnuplot-nox as root); plots skipped"
HAVE_TIME=0
[ -x /usr/bin/time ] && HAVE_TIME=1

# ---- the helper programs in bench/, against the built core library ----
CFLAGS="-std=c17 -O2 -march=x86-64-v2 -Isrc"
LIBS="$BUILD/libslcore.a -lembree3 -lOpenEXRCore-3_1 -lpng -lz -lmpi -lpthread -lm"
for t in embree_raw exrmse pixelnoise exrerr medianerr firsthit; do
    gcc $CFLAGS "bench/$t.c" $LIBS -o "$WORK/$t" 2>"$WORK/$t.log" ||
        say "bench: could not build bench/$t.c: $(head -3 "$WORK/$t.log")"
done
# The ray recorder, preloaded into the renderer (section 3).
gcc $CFLAGS -shared -fPIC bench/raylog.c -ldl -lpthread -o "$WORK/raylog.so" 2>"$WORK/raylog.log" ||
    say "bench: could not build bench/raylog.c: $(head -3 "$WORK/raylog.log")"

# ---- one render, its figures appended to $WORK/results ----
# run_render TAG REPEAT ARGS...: TAG names the configuration; the line holds
# tag repeat seconds(render) samples/s rays/s rays shadow_rays layers rss_kb wall
RESULTS=$WORK/results
: >"$RESULTS"
jnum() { sed -n "s/^ *\"$1\": *\([-0-9.eE+]*\).*/\1/p" "$2" | head -1; }
run_render() {
    local tag=$1 rep=$2
    shift 2
    local st=$WORK/stats.json tf=$WORK/time.txt
    rm -f "$st"
    if [ "$HAVE_TIME" = 1 ]; then
        /usr/bin/time -f "%M %e" -o "$tf" "$BIN" render "$@" --no-preview --stats "$st" \
            >/dev/null 2>"$WORK/render.log"
    else
        "$BIN" render "$@" --no-preview --stats "$st" >/dev/null 2>"$WORK/render.log"
        echo "0 0" >"$tf"
    fi
    if [ ! -s "$st" ]; then
        say "bench: render failed ($tag): $(tail -2 "$WORK/render.log")"
        return 1
    fi
    local layers
    layers=$(grep -c '{"name":' "$st")
    printf '%s %s %s %s %s %s %s %s %s %s\n' "$tag" "$rep" "$(jnum seconds "$st")" \
        "$(jnum samples_per_second "$st")" "$(jnum rays_per_second "$st")" "$(jnum rays "$st")" \
        "$(jnum shadow_rays "$st")" "$layers" $(cat "$tf") >>"$RESULTS"
}
# field TAG COLUMN: every value of a column for a tag (columns as above, from 3)
field() { awk -v t="$1" -v c="$2" '$1 == t { print $c }' "$RESULTS"; }
median() { sort -g | awk '{ a[NR] = $1 } END { if (NR) print (NR % 2 ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2) }'; }
med() { field "$1" "$2" | median; }
# ratio_med A B: median over repeats of seconds(A) / seconds(B)
ratio_med() {
    awk -v a="$1" -v b="$2" '$1 == a { x[$2] = $3 } $1 == b { y[$2] = $3 }
        END { for (r in x) if (r in y && y[r] > 0) print x[r] / y[r] }' "$RESULTS" | median
}
# spread A B: min-max of the per-repeat ratios
spread() {
    awk -v a="$1" -v b="$2" '$1 == a { x[$2] = $3 } $1 == b { y[$2] = $3 }
        END { for (r in x) if (r in y && y[r] > 0) print x[r] / y[r] }' "$RESULTS" |
        sort -g | awk 'NR == 1 { lo = $1 } { hi = $1 } END { if (NR) printf "%.3f-%.3f", lo, hi }'
}
fmt() { awk -v v="${1:-}" -v f="$2" 'BEGIN { if (v == "") print "n/a"; else printf f, v }'; }
goal() { awk -v v="${1:-}" -v g="$2" -v op="$3" 'BEGIN { if (v == "") print "n/a";
    else if ((op == "<" && v < g) || (op == ">=" && v >= g)) print "met"; else print "**missed**" }'; }

MD=$WORK/report.md
: >"$MD"
md() { printf '%s\n' "$*" >>"$MD"; }
# absent FILE...: true, and the report says so, if one of the files is missing.
absent() {
    local f
    for f in "$@"; do
        [ -e "$f" ] || { md "($f is absent: not measured.)"; md ""; return 0; }
    done
    return 1
}

# goal_row KEY GOAL MEASURED VERDICT: a row of the table of issue 17's goals at the top of
# the report (rows sorted by KEY); bench/cycles.sh writes its rows there too.
GOALS=$WORK/goals
: >"$GOALS"
export BENCH_GOALS=$GOALS
goal_row() { printf '%s | %s | %s | %s |\n' "$1" "$2" "$3" "$4" >>"$GOALS"; }

SHADOW=$SCENES/shadow-layers/shadow.pbrt
COFFEE=$SCENES/coffee/scene.pbrt
if [ "$QUICK" = 1 ]; then
    SW=360 SH=203 SSPP=16 CW=200 CH=250 CSPP=8
else
    SW=720 SH=405 SSPP=16 CW=400 CH=500 CSPP=16
fi

# ======================= 1. overhead of layers =======================
section_overhead() {
    md "## 1. Overhead of shadow layers"
    md ""
    md "Render time (the renderer's own, without parsing and BVH build) with N casters over"
    md "the time of \`--plain\` at equal spp, 2 threads; median of $REPEATS interleaved repeats"
    md "(min-max of the per-repeat ratios in brackets)."
    md ""
    # The last entry of each list is the most casters again with --skip-mode both.
    local s_cfg=("--plain" "--casters Glass" "--casters Glass,Mirror" "--casters Glass,Mirror,Plastic"
        "--casters Glass,Mirror,Plastic --skip-mode both")
    local c_names=(Glass Metal Plastic_Orange Plastic_Black Floor)
    local c_cfg=("--plain") list="" i
    for i in 0 1 2 3 4; do
        list=${list:+$list,}${c_names[$i]}
        c_cfg+=("--casters $list")
    done
    c_cfg+=("--casters $list --skip-mode both")
    local have_s=0 have_c=0 r
    [ -f "$SHADOW" ] && have_s=1
    [ -f "$COFFEE" ] && have_c=1
    # warm-up (file cache), then the interleaved repeats
    [ $have_s = 1 ] && run_render warm 0 "$SHADOW" --plain --width $SW --height $SH --spp 1 \
        --threads 2 -o "$WORK/o.exr"
    [ $have_c = 1 ] && run_render warm 0 "$COFFEE" --plain --width $CW --height $CH --spp 1 \
        --threads 2 -o "$WORK/o.exr"
    for r in $(seq "$REPEATS"); do
        say "bench 1: repeat $r/$REPEATS"
        if [ $have_s = 1 ]; then
            for i in "${!s_cfg[@]}"; do
                run_render "s$i" "$r" "$SHADOW" ${s_cfg[$i]} --width $SW --height $SH \
                    --spp $SSPP --threads 2 -o "$WORK/o.exr"
            done
        fi
        if [ $have_c = 1 ]; then
            for i in "${!c_cfg[@]}"; do
                run_render "c$i" "$r" "$COFFEE" ${c_cfg[$i]} --width $CW --height $CH \
                    --spp $CSPP --threads 2 -o "$WORK/o.exr"
            done
        fi
    done
    local paper=("" 1.13 1.17 1.20 "" 1.37)
    if [ $have_s = 1 ]; then
        md "**shadow-layers/shadow.pbrt** (Glass, Mirror, Plastic; ${SW}x${SH}, $SSPP spp, halton):"
        md ""
        md "| casters | median s | ratio to --plain | paper (teaser) |"
        md "|---|---:|---:|---:|"
        : >"$WORK/plot_s.dat"
        for i in "${!s_cfg[@]}"; do
            local m rt
            m=$(med "s$i" 3)
            rt=$(ratio_med "s$i" s0)
            local n=$i
            [ $i = 4 ] && n=3
            md "| $n (\`${s_cfg[$i]}\`) | $(fmt "$m" %.3f) | $(fmt "$rt" %.3f) ($(spread "s$i" s0)) | ${paper[$i]:--} |"
            [ $i -le 3 ] && echo "$i $rt" >>"$WORK/plot_s.dat"
        done
        md ""
        S3=$(ratio_med s3 s0)
        md "Goal: under 1.05 at 3 casters: $(fmt "$S3" %.3f), $(goal "$S3" 1.05 "<"). With"
        md "\`--skip-mode both\` the extra path tails cost $(fmt "$(ratio_med s4 s0)" %.3f) at equal spp, for"
        md "less noise in every layer (section 2)."
        md ""
        local sp s3p
        sp=$(med s0 4)
        s3p=$(med s3 4)
        SPS_PLAIN=$sp SPS_3=$s3p
        local m_p m_3
        m_p=$(awk -v v="${sp:-0}" 'BEGIN { printf "%.3f", v / 1e6 }')
        m_3=$(awk -v v="${s3p:-0}" 'BEGIN { printf "%.3f", v / 1e6 }')
        md "Samples per second at ${SW}x${SH}, $SSPP spp, 2 threads: \`--plain\` $m_p M/s, 3 casters"
        md "$m_3 M/s. The paper's implementation does about 0.83 M/s there; goal twice that"
        md "(1.66 M/s) with 3 casters: $(goal "$m_3" 1.66 ">=")."
        [ "$QUICK" = 1 ] && md "(Quick mode: ${SW}x${SH}, not the paper's 720x405.)"
        md ""
    fi
    if [ $have_c = 1 ]; then
        md "**coffee/scene.pbrt** (about 235k triangles; ${CW}x${CH}, $CSPP spp, its sobol sampler;"
        md "casters added in the order ${c_names[*]}):"
        md ""
        md "| casters | median s | ratio to --plain |"
        md "|---|---:|---:|"
        : >"$WORK/plot_c.dat"
        for i in "${!c_cfg[@]}"; do
            local m rt
            m=$(med "c$i" 3)
            rt=$(ratio_med "c$i" c0)
            local n=$i label=""
            [ $i = 6 ] && n=5 label=", \`--skip-mode both\`"
            md "| $n$label | $(fmt "$m" %.3f) | $(fmt "$rt" %.3f) ($(spread "c$i" c0)) |"
            [ $i -le 5 ] && echo "$i $rt" >>"$WORK/plot_c.dat"
        done
        md ""
        local c5
        c5=$(ratio_med c5 c0)
        md "Goal: under 1.10 at 5 casters (the paper: up to 1.37): $(fmt "$c5" %.3f), $(goal "$c5" 1.10 "<");"
        md "$(fmt "$(ratio_med c6 c0)" %.3f) with \`--skip-mode both\`."
        md "Cycles' single shadow catcher costs about 1.5."
        md ""
    fi
    [ $have_s = 0 ] && [ $have_c = 0 ] && md "(The scenes in $SCENES are absent: not measured.)"
    if command -v gnuplot >/dev/null && { [ -s "$WORK/plot_s.dat" ] || [ -s "$WORK/plot_c.dat" ]; }; then
        printf '1 1.13\n2 1.17\n3 1.20\n5 1.37\n' >"$WORK/plot_p.dat"
        local plots="'$WORK/plot_p.dat' w lp pt 4 lc rgb '#999999' t 'paper (its implementation)'"
        [ -s "$WORK/plot_s.dat" ] && plots="$plots, '$WORK/plot_s.dat' w lp pt 7 lw 2 lc rgb '#d9480f' t 'shadow.pbrt'"
        [ -s "$WORK/plot_c.dat" ] && plots="$plots, '$WORK/plot_c.dat' w lp pt 5 lw 2 lc rgb '#1c6fb0' t 'coffee'"
        gnuplot <<EOF 2>"$WORK/gp.log" && md "![overhead](bench-overhead.png)" && md ""
set terminal pngcairo size 900,450 font ',11'
set output '$PLOTDIR/bench-overhead.png'
set title 'Cost of shadow layers: time / time of --plain (equal spp)'
set xlabel 'casters'; set ylabel 'time ratio'
set xrange [-0.3:5.3]; set yrange [*<0.95:1.6<*]; set grid; set key outside right
plot 1.05 dt 2 lc rgb '#2a9d2a' t 'goal at 3 casters', 1.10 dt 3 lc rgb '#2a9d2a' t 'goal at 5', \
     1.5 dt 4 lc rgb '#cc6666' t 'Cycles shadow catcher', $plots
EOF
    fi
}

# ======================= 2. against the naive method =======================
section_naive() {
    md "## 2. Against the naive method (1 + 2N renders)"
    md ""
    absent "$SHADOW" "$WORK/exrmse" && return
    local W=96 H=54 SPP=16 RSPP=512 names=(Glass Mirror Plastic)
    [ "$QUICK" = 1 ] && W=64 H=36 RSPP=256
    local C="--width $W --height $H --threads 2"
    # Reference T_c - B_c: two seeds each, averaged; their disagreement gives the
    # reference's own noise, subtracted from every error below.
    local c k sd r n
    say "bench 2: references ($RSPP spp x 2 seeds x 6)"
    for c in "${names[@]}"; do
        for k in invisible blackbody; do
            for sd in 1001 1002; do
                run_render "ref" 0 "$SHADOW" --casters "$(IFS=,; echo "${names[*]}")" --reference "$k:$c" \
                    $C --spp $RSPP --seed $sd -o "$WORK/ref_${c}_${k}_$sd.exr"
            done
        done
    done
    for sd in 1001 1002; do
        run_render "ref" 0 "$SHADOW" --plain $C --spp $RSPP --seed $sd -o "$WORK/ref_plain_$sd.exr"
    done
    declare -A refnoise
    for c in "${names[@]}"; do
        local d
        d=$("$WORK/exrmse" "$WORK/ref_${c}_invisible_1001.exr-$WORK/ref_${c}_blackbody_1001.exr" \
            "$WORK/ref_${c}_invisible_1002.exr-$WORK/ref_${c}_blackbody_1002.exr" | awk '{ print $2 }')
        refnoise[$c]=$(awk -v d="$d" 'BEGIN { print d / 4 }') # var of the 2-seed mean
    done
    refnoise[I]=$("$WORK/exrmse" "$WORK/ref_plain_1001.exr" "$WORK/ref_plain_1002.exr" |
        awk '{ print $2 / 4 }')
    refspec() {
        echo "$WORK/ref_$1_invisible_1001.exr,$WORK/ref_$1_invisible_1002.exr-$WORK/ref_$1_blackbody_1001.exr,$WORK/ref_$1_blackbody_1002.exr"
    }
    # Interleaved repeats, a new seed per repeat; errors averaged over repeats.
    # Layer errors are heavy-tailed (rare caustic paths), so this section takes
    # more repeats than the timing sections and reports their standard error.
    local R2=$((REPEATS * 3)) mode
    : >"$WORK/mse"
    for r in $(seq "$R2"); do
        say "bench 2: repeat $r/$R2"
        for n in 1 2 3; do
            local list
            list=$(echo "${names[@]:0:$n}" | tr ' ' ',')
            for mode in random both; do
                run_render "one${mode}$n" "$r" "$SHADOW" --casters "$list" --skip-mode $mode $C \
                    --spp $SPP --seed "$r" -o "$WORK/one$n.exr"
                for c in "${names[@]:0:$n}"; do
                    echo "one${mode}$n $c $r $("$WORK/exrmse" "$WORK/one$n.exr:Shadow.$c" "$(refspec "$c")" |
                        awk '{ print $2, $8 }')" >>"$WORK/mse"
                done
                [ $n = 3 ] && echo "main$mode I $r $("$WORK/exrmse" "$WORK/one$n.exr" \
                    "$WORK/ref_plain_1001.exr,$WORK/ref_plain_1002.exr" | awk '{ print $2, $8 }')" >>"$WORK/mse"
            done
        done
        run_render "nmain" "$r" "$SHADOW" --plain $C --spp $SPP --seed "$r" -o "$WORK/nmain.exr"
        for c in "${names[@]}"; do
            for k in invisible blackbody; do
                run_render "n_${c}_$k" "$r" "$SHADOW" --casters "$(IFS=,; echo "${names[*]}")" \
                    --reference "$k:$c" $C --spp $SPP --seed "$r" -o "$WORK/n_${c}_$k.exr"
            done
            echo "naive $c $r $("$WORK/exrmse" "$WORK/n_${c}_invisible.exr-$WORK/n_${c}_blackbody.exr" \
                "$(refspec "$c")" | awk '{ print $2, $8 }')" >>"$WORK/mse"
        done
    done
    # msestat KIND "CASTERS": per repeat the mean over the casters of the MSE
    # minus the reference's noise; prints the mean over repeats and its standard error.
    msestat() {
        local noise="" cc
        for cc in $2; do noise="$noise $cc=${refnoise[$cc]}"; done
        awk -v k="$1" -v cs="$2" -v noise="$noise" '
            BEGIN { n = split(cs, c, " "); for (i = 1; i <= n; i++) want[c[i]] = 1
                    m = split(noise, z, " "); for (i = 1; i <= m; i++) { split(z[i], kv, "="); nz[kv[1]] = kv[2] } }
            $1 == k && ($2 in want) { v[$3] += ($4 - nz[$2]) / n }
            END { for (r in v) { s += v[r]; q += v[r] * v[r]; t++ }
                  if (t) { mu = s / t; var = t > 1 ? (q - t * mu * mu) / (t - 1) : 0
                           printf "%g %g\n", mu, sqrt(var > 0 ? var / t : 0) } }' "$WORK/mse"
    }
    # paired_equal KIND_A KIND_B: every (caster, seed) MSE of A equals B's to 1e-3.
    paired_equal() {
        awk -v a="$1" -v b="$2" '$1 == a { x[$2 " " $3] = $4 } $1 == b { y[$2 " " $3] = $4 }
            END { n = 0; for (k in x) { if (!(k in y)) exit 1; d = x[k] - y[k]; if (d < 0) d = -d
                  if (d > 1e-3 * (y[k] > 0 ? y[k] : -y[k]) + 1e-30) exit 1; n++ }
                  exit n > 0 ? 0 : 1 }' "$WORK/mse"
    }
    md "shadow.pbrt (casters Glass, Mirror, Plastic, its catchers), ${W}x${H}, $SPP spp per render;"
    md "reference \`T_c - B_c\` from \`--reference invisible|blackbody\` at 2 x $RSPP spp (its own"
    md "noise, estimated from its two seeds, is subtracted). Errors are means over the N layers"
    md "and $R2 seeds (+- one standard error over the seeds); times are render seconds (medians)."
    md "Naive time is the sum of its 1 + 2N renders (\`--plain\`, then \`T_c\` and \`B_c\` per"
    md "caster). Efficiency is 1 / (MSE x time); equal-time MSE scales the naive error to the"
    md "single pass's time. The single pass runs in both skip modes: \`random\` (METHOD.md's coin"
    md "flip, p = 0.5, the default) and \`both\` (every skip decision followed both ways)."
    md ""
    md "| N | skip mode | single pass s | its MSE | naive s | naive MSE | naive MSE at equal time | efficiency ratio |"
    md "|---|---|---:|---:|---:|---:|---:|---:|"
    : >"$WORK/plot_e.dat"
    for n in 1 2 3; do
        local cs ts tn ms mn eq eff line ms_se mn_se eff_se
        cs="${names[*]:0:$n}"
        tn=$(med nmain 3)
        for c in $cs; do
            tn=$(awk -v t="$tn" -v a="$(med "n_${c}_invisible" 3)" -v b="$(med "n_${c}_blackbody" 3)" \
                'BEGIN { print t + a + b }')
        done
        read -r mn mn_se <<<"$(msestat naive "$cs")"
        line="$n"
        for mode in random both; do
            ts=$(med "one${mode}$n" 3)
            read -r ms ms_se <<<"$(msestat "one${mode}$n" "$cs")"
            eq=$(awk -v m="$mn" -v a="$tn" -v b="$ts" 'BEGIN { if (b > 0) print m * a / b }')
            eff=$(awk -v ms="$ms" -v mn="$mn" -v ts="$ts" -v tn="$tn" \
                'BEGIN { if (ms > 0 && ts > 0) print (mn * tn) / (ms * ts) }')
            eff_se=$(awk -v e="$eff" -v ms="$ms" -v a="$ms_se" -v mn="$mn" -v b="$mn_se" \
                'BEGIN { if (e != "" && ms > 0 && mn > 0) printf "%.2f", e * sqrt((a / ms) ^ 2 + (b / mn) ^ 2) }')
            # Seed by seed equal errors (skip mode both): the MSE ratio is exactly 1.
            paired_equal "one${mode}$n" naive && eff_se="0 (MSE equal seed by seed)"
            [ $n = 3 ] && [ $mode = random ] && EFF3=$eff
            [ $n = 3 ] && [ $mode = both ] && EFF3B=$eff
            md "| $n | $mode | $(fmt "$ts" %.3f) | $(fmt "$ms" %.3e) +- $(fmt "$ms_se" %.1e) | $(fmt "$tn" %.3f) | $(fmt "$mn" %.3e) +- $(fmt "$mn_se" %.1e) | $(fmt "$eq" %.3e) | $(fmt "$eff" %.2f) +- ${eff_se:-n/a} |"
            line="$line $eff"
        done
        echo "$line" >>"$WORK/plot_e.dat"
    done
    md ""
    local bad
    bad=$(awk '{ s += $5 } END { print s + 0 }' "$WORK/mse")
    [ "$bad" -gt 0 ] && md "Note: $bad non-finite pixel values in the test renders were counted as 0 (a renderer bug to fix)." && md ""
    local mr mr_se mb mb_se
    read -r mr mr_se <<<"$(msestat mainrandom I)"
    read -r mb mb_se <<<"$(msestat mainboth I)"
    md "The main layer \`I\` of the same N = 3 renders, against a plain render at 2 x $RSPP spp:"
    md "MSE $(fmt "$mr" %.3e) +- $(fmt "$mr_se" %.1e) with \`random\`, $(fmt "$mb" %.3e) +- $(fmt "$mb_se" %.1e)"
    md "with \`both\` (ratio $(awk -v a="$mr" -v b="$mb" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "n/a" }'); per sample \`both\` cannot be noisier, since the coin flip"
    md "multiplies the second moment of the paths that meet a caster by 1/p or 1/(1-p), but caustic"
    md "fireflies through the Glass make this MSE heavy-tailed: read the standard errors)."
    md "With \`both\` each layer's MSE equals the naive one seed by seed (the layer is exactly"
    md "\`T_c - B_c\` of the same seed, tests/test_layers_statistics.c), so its efficiency ratio is the"
    md "time ratio alone; \`random\`'s is noisier to measure, being dominated by a few seeds"
    md "with a caustic firefly that it finds half as often and weighs twice."
    md ""
    md "Goal: the single pass at least 3 times more efficient at N = 3: $(fmt "${EFF3:-}" %.2f) with"
    md "the default \`--skip-mode random\` (p = 0.5), $(goal "${EFF3:-}" 3 ">="); $(fmt "${EFF3B:-}" %.2f) with"
    md "\`--skip-mode both\`, $(goal "${EFF3B:-}" 3 ">=")."
    md ""
    if command -v gnuplot >/dev/null && [ -s "$WORK/plot_e.dat" ]; then
        gnuplot <<EOF 2>>"$WORK/gp.log" && md "![efficiency](bench-naive.png)" && md ""
set terminal pngcairo size 720,400 font ',11'
set output '$PLOTDIR/bench-naive.png'
set title 'Single pass vs 1 + 2N renders: efficiency ratio (MSE x time)'
set xlabel 'casters N'; set ylabel 'naive MSE x time / single-pass MSE x time'
set xrange [0.5:3.5]; set yrange [0:*]; set grid; set boxwidth 0.3; set style fill solid 0.6
plot '$WORK/plot_e.dat' u (\$1-0.16):2 w boxes lc rgb '#3b6fb6' t 'skip mode random (p = 0.5)', \
     '' u (\$1+0.16):3 w boxes lc rgb '#e07b39' t 'skip mode both', \
     3 dt 2 lc rgb '#2a9d2a' t 'goal at N = 3'
EOF
    fi
}

# ======================= 3. against the hardware =======================
# record TAG ARGS...: the Embree queries of a 1-thread render into $WORK/rays_TAG.bin,
# and its --stats into $WORK/rec_TAG.json.
record() {
    local tag=$1
    shift
    RAYLOG=$WORK/rays_$tag.bin LD_PRELOAD=$WORK/raylog.so "$BIN" render "$@" --threads 1 \
        --no-preview --stats "$WORK/rec_$tag.json" -o "$WORK/o.exr" >/dev/null 2>"$WORK/render.log" ||
        say "bench: recording failed ($tag): $(tail -2 "$WORK/render.log")"
}
# replay TAG REPEAT SCENE: one timing of the recorded rays at 1 and 2 threads (the
# first repeat also checks every answer); lines "REPEAT TAG replay ..." in $WORK/replay.
replay() {
    [ -s "$WORK/rays_$1.bin" ] || return 0
    local chk=--no-check
    [ "$2" = 1 ] && chk=
    "$WORK/embree_raw" "$3" --replay "$WORK/rays_$1.bin" 2 1 $chk | sed "s/^/$2 $1 /" >>"$WORK/replay"
}
# rep TAG THREADS: median M rays/s of the replay
rep() { awk -v k="$1" -v t="$2" '$2 == k && $4 == "threads" && $5 == t { print $7 }' "$WORK/replay" | median; }
# rec_line TAG: the count of rays recorded, against the render's --stats count, and the check
rec_line() {
    local n st bad
    n=$(awk -v k="$1" '$1 == 1 && $2 == k && $4 == "rays" { print $5 }' "$WORK/replay")
    bad=$(awk -v k="$1" '$1 == 1 && $2 == k && $4 == "rays" { print $NF }' "$WORK/replay")
    st=$(jnum rays "$WORK/rec_$1.json" 2>/dev/null)
    [ -n "$n" ] || { echo "n/a"; return; }
    printf '%s (the render'"'"'s --stats: %s; replayed answers differing from the render'"'"'s: %s)' \
        "$n" "${st:-n/a}" "$bad"
}

# The Cornell box's rays, replayed as shadow.pbrt's above; "share of traversal" is the
# replay's time over the render's for the same rays (= the fraction of replay).
section_rays_cornell() {
    md "Cornell box (\`cornell-box/scene.pbrt\`), ${CBW}x${CBW}, $CBSPP spp, \`--plain\`; rays recorded: $(rec_line cb)."
    md ""
    md "| threads | render M rays/s | shadow-ray share | raw mix M rays/s | fraction of raw | replay M rays/s | fraction of replay (share of traversal) |"
    md "|---|---:|---:|---:|---:|---:|---:|"
    local t
    for t in 1 2; do
        local rr f mix rp fr
        rr=$(med "cb$t" 5)
        f=$(awk -v a="$(med "cb$t" 7)" -v b="$(med "cb$t" 6)" 'BEGIN { if (b > 0) print a / b }')
        mix=$(rmix "$f" $t "$WORK/raw_cb")
        rp=$(rep cb $t)
        fr=$(awk -v a="$rr" -v m="$rp" 'BEGIN { if (m > 0) print a / 1e6 / m }')
        eval "RF_cb$t=\$fr"
        md "| $t | $(fmt "$rr" %.0f | awk '{ printf "%.2f", $1 / 1e6 }') | $(fmt "$f" %.2f) | $(fmt "$mix" %.2f) | $(awk -v a="$rr" -v m="$mix" 'BEGIN { if (m > 0) printf "%.2f", a / 1e6 / m; else print "n/a" }') | $(fmt "$rp" %.2f) | $(awk -v a="$rr" -v m="$rp" 'BEGIN { if (m > 0) printf "%.2f", a / 1e6 / m; else print "n/a" }') |"
    done
    md ""
}

section_rays() {
    md "## 3. Rays per second against Embree's raw rate"
    md ""
    absent "$WORK/embree_raw" "$SHADOW" && return
    local scn=$SHADOW W=$SW H=$SH r t
    local secs=1
    [ "$QUICK" = 1 ] && secs=0.4
    local cbox=$SCENES/cornell-box/scene.pbrt CBW=160 CBSPP=16
    [ "$QUICK" = 1 ] && CBW=80
    local casters="--casters Glass,Mirror,Plastic"
    # The render's own rays, recorded once per configuration at 1 thread (a
    # deterministic order) by bench/raylog.c preloaded into the renderer.
    : >"$WORK/replay"
    if [ -s "$WORK/raylog.so" ]; then
        record rp "$scn" --plain --width $W --height $H --spp $SSPP
        record r3 "$scn" $casters --width $W --height $H --spp $SSPP
        record cb "$cbox" --plain --width $CBW --height $CBW --spp $CBSPP
    fi
    : >"$WORK/raw"
    : >"$WORK/raw_cb"
    for r in $(seq "$REPEATS"); do
        say "bench 3: repeat $r/$REPEATS"
        "$WORK/embree_raw" "$scn" $secs 2 | sed "s/^/$r /" >>"$WORK/raw"
        "$WORK/embree_raw" "$cbox" $secs 2 | sed "s/^/$r /" >>"$WORK/raw_cb"
        for t in 1 2; do
            run_render "rp$t" "$r" "$scn" --plain --width $W --height $H --spp $SSPP --threads $t \
                -o "$WORK/o.exr"
            run_render "r3$t" "$r" "$scn" $casters --width $W --height $H \
                --spp $SSPP --threads $t -o "$WORK/o.exr"
            run_render "cb$t" "$r" "$cbox" --plain --width $CBW --height $CBW --spp $CBSPP \
                --threads $t -o "$WORK/o.exr"
        done
        replay rp "$r" "$scn"
        replay r3 "$r" "$scn"
        replay cb "$r" "$cbox"
    done
    rm -f "$WORK"/rays_*.bin
    # raw KIND THREADS COLUMN(closest|occluded) [FILE]
    raw() { awk -v k="$1" -v t="$2" -v c="$3" '$3 == k && $5 == t { print (c == "closest" ? $7 : $9) }' "${4:-$WORK/raw}" | median; }
    # rmix SHADOW_SHARE THREADS [FILE]: the random secondary rays in that proportion of any-hit rays
    rmix() { awk -v f="$1" -v c="$(raw secondary "$2" closest "${3:-}")" -v o="$(raw secondary "$2" occluded "${3:-}")" \
        'BEGIN { if (f != "" && c > 0 && o > 0) print 1 / ((1 - f) / c + f / o) }'; }
    md "shadow.pbrt, ${W}x${H}, $SSPP spp. Raw: \`bench/embree_raw\` casts random rays through the"
    md "renderer's own accel (same Embree scenes, flags and exact spheres): \"box\" rays start"
    md "anywhere in the scene bounds, \"secondary\" rays at the points camera rays see, both in"
    md "uniformly random directions; M rays/s, medians of $REPEATS."
    md ""
    md "| threads | box closest | box any-hit | secondary closest | secondary any-hit |"
    md "|---|---:|---:|---:|---:|"
    for t in 1 2; do
        md "| $t | $(fmt "$(raw box $t closest)" %.2f) | $(fmt "$(raw box $t occluded)" %.2f) | $(fmt "$(raw secondary $t closest)" %.2f) | $(fmt "$(raw secondary $t occluded)" %.2f) |"
    done
    md ""
    md "The render's rate (all rays: camera, bounce and light connections) against the raw rate"
    md "of secondary rays mixed in the render's own proportion of any-hit (shadow) rays:"
    md ""
    md "| render | threads | M rays/s | shadow-ray share | raw mix M rays/s | fraction of raw | replay M rays/s | fraction of replay |"
    md "|---|---|---:|---:|---:|---:|---:|---:|"
    local tag frac
    for tag in rp r3; do
        for t in 1 2; do
            local rr f mix rp rfrac
            rr=$(med "$tag$t" 5)
            f=$(awk -v a="$(med "$tag$t" 7)" -v b="$(med "$tag$t" 6)" 'BEGIN { if (b > 0) print a / b }')
            mix=$(rmix "$f" $t)
            frac=$(awk -v a="$rr" -v m="$mix" 'BEGIN { if (m > 0) print a / 1e6 / m }')
            rp=$(rep "$tag" $t)
            rfrac=$(awk -v a="$rr" -v m="$rp" 'BEGIN { if (m > 0) print a / 1e6 / m }')
            eval "FR_$tag$t=\$frac RF_$tag$t=\$rfrac"
            md "| $([ $tag = rp ] && echo "\`--plain\`" || echo "3 casters") | $t | $(fmt "$rr" %.0f | awk '{ printf "%.2f", $1 / 1e6 }') | $(fmt "$f" %.2f) | $(fmt "$mix" %.2f) | $(fmt "$frac" %.2f) | $(fmt "$rp" %.2f) | $(fmt "$rfrac" %.2f) |"
        done
    done
    md ""
    md "The replay columns trace the render's own rays: every Embree query of a 1-thread"
    md "render of the same image, recorded by \`bench/raylog.c\` (preloaded into the unchanged"
    md "renderer), traced by \`embree_raw --replay\` in the recorded order with the recorded kind"
    md "(closest or any-hit, the recorded tnear/tfar; camera rays the render traces as Embree packets"
    md "as the same packets) and no shading; for 3 casters the replay's"
    md "context filter gives the recorded decisions, so the traversal is the render's. 2 threads"
    md "take 4096-ray chunks of the order in turn. Replayed answers are checked against the render's."
    md "Rays recorded: $(rec_line rp) (\`--plain\`), $(rec_line r3) (3 casters)."
    md ""
    local sc_r sc_raw
    sc_r=$(ratio_med rp1 rp2)
    sc_raw=$(awk -v a="$(raw secondary 2 closest)" -v b="$(raw secondary 1 closest)" 'BEGIN { if (b > 0) print a / b }')
    md "Scaling, 2 threads over 1 (time ratio, \`--plain\`): $(fmt "$sc_r" %.2f), $(goal "$sc_r" 1.8 ">=") (goal 1.8);"
    md "3 casters: $(fmt "$(ratio_med r31 r32)" %.2f); raw secondary closest-hit: $(fmt "$sc_raw" %.2f)."
    md "Goal: at least 60% of the raw rate: \`--plain\` at 2 threads $(fmt "${FR_rp2:-}" %.2f),"
    md "$(goal "${FR_rp2:-}" 0.6 ">="); 3 casters $(fmt "${FR_r32:-}" %.2f), $(goal "${FR_r32:-}" 0.6 ">=")."
    md ""
    md "Against the replay of the render's own rays (the goal's \"same ray mix\"): \`--plain\` at"
    md "2 threads $(fmt "${RF_rp2:-}" %.2f), $(goal "${RF_rp2:-}" 0.6 ">="); 3 casters $(fmt "${RF_r32:-}" %.2f), $(goal "${RF_r32:-}" 0.6 ">=")"
    md "(1 thread: $(fmt "${RF_rp1:-}" %.2f) and $(fmt "${RF_r31:-}" %.2f))."
    md ""
    section_rays_cornell
    local both
    both=$(awk -v a="${RF_rp1:-}" -v b="${RF_rp2:-}" 'BEGIN { if (a != "" && b != "") print (a < b ? a : b) }')
    goal_row 2rays "render rays >= 0.6 of Embree's raw rate for the same ray mix, 1 / 2 threads" \
        "shadow.pbrt: replay of its own rays $(fmt "${RF_rp1:-}" %.2f) / $(fmt "${RF_rp2:-}" %.2f) (random mix $(fmt "${FR_rp1:-}" %.2f) / $(fmt "${FR_rp2:-}" %.2f)); Cornell box $(fmt "${RF_cb1:-}" %.2f) / $(fmt "${RF_cb2:-}" %.2f) of its replay" \
        "$(goal "$both" 0.6 ">=")"
    section_noise
}

# The commit before issue 17's first change: its plain path tracer is the one the issue
# measured 1.17x noisier per sample than pbrt-v3 on the paper's scene.
ISSUE17_BASE=4351040
# build_issue_base: that commit's renderer in $WORK/base17 (from the repository's history).
build_issue_base() {
    local d=$WORK/base17
    git cat-file -e "$ISSUE17_BASE^{commit}" 2>/dev/null || return 1
    mkdir -p "$d/src" && git archive "$ISSUE17_BASE" | tar -x -C "$d/src" || return 1
    cmake -S "$d/src" -B "$d/b" -DCMAKE_BUILD_TYPE=Release -DSL_WERROR=OFF >"$d/log" 2>&1 &&
        make -C "$d/b" -j"$(nproc)" shadowlayers >>"$d/log" 2>&1 && [ -x "$d/b/shadowlayers" ]
}

# Per-sample noise on the paper's scene (issue 17): the median pixel error at
# 64 spp against a long reference of our own, light selection by power against
# the spatial grid (the same binary, --light-sampler), and the issue's own build.
section_noise() {
    md "### 3b. Per-sample noise on the paper's scene"
    md ""
    absent "$WORK/medianerr" "$SHADOW" && return
    local W=80 H=45 RSPP=4096 seeds="1 2 3 4 5 6 7 8" ls i
    [ "$QUICK" = 1 ] && RSPP=1024 seeds="1 2 3 4"
    local dir=$WORK/noise C="--plain --width $W --height $H --threads 2 --quiet --no-preview"
    mkdir -p "$dir"
    say "bench 3b: reference ($RSPP spp)"
    "$BIN" render "$SHADOW" $C --spp $RSPP --seed 1000 --light-sampler power -o "$dir/ref.exr"
    for i in $seeds; do
        for ls in power spatial; do
            "$BIN" render "$SHADOW" $C --spp 64 --seed "$i" --light-sampler $ls -o "$dir/${ls}_$i.exr"
        done
    done
    local old=""
    say "bench 3b: the build of $ISSUE17_BASE"
    if build_issue_base; then
        old=$WORK/base17/b/shadowlayers
        for i in $seeds; do
            "$old" render "$SHADOW" $C --spp 64 --seed "$i" -o "$dir/issue_$i.exr"
        done
    fi
    md "shadow.pbrt \`--plain\`, ${W}x${H}: renders at 64 spp with $(echo $seeds | wc -w) seeds against a"
    md "reference of $RSPP spp (another seed, light selection by power). A pixel's error: the root"
    md "of its squared error over R, G, B and the seeds; relative: over the reference's value."
    md ""
    md "| light selection | median pixel error | median relative error | MSE |"
    md "|---|---:|---:|---:|"
    local e p_med="" s_med=""
    for ls in power spatial; do
        e=$("$WORK/medianerr" "$dir/ref.exr" "$dir/${ls}"_*.exr)
        [ $ls = power ] && p_med=$(echo "$e" | awk '{print $2}')
        [ $ls = spatial ] && s_med=$(echo "$e" | awk '{print $2}')
        md "| \`--light-sampler $ls\` | $(echo "$e" | awk '{print $2}') | $(echo "$e" | awk '{print $4}') | $(echo "$e" | awk '{print $6}') |"
    done
    local o_med="" ratio="" inferred=""
    if [ -n "$old" ]; then
        e=$("$WORK/medianerr" "$dir/ref.exr" "$dir"/issue_*.exr)
        o_med=$(echo "$e" | awk '{print $2}')
        md "| issue 17's starting point ($ISSUE17_BASE, selection by power) | $o_med | $(echo "$e" | awk '{print $4}') | $(echo "$e" | awk '{print $6}') |"
        ratio=$(awk -v a="$o_med" -v b="$s_med" 'BEGIN { if (a > 0 && b > 0) print a / b }')
        inferred=$(awk -v r="$ratio" 'BEGIN { if (r > 0) print 1.17 / r }')
    fi
    md ""
    md "Median error, power over spatial: $(awk -v a="$p_med" -v b="$s_med" 'BEGIN { if (b > 0) printf "%.3f", a / b; else print "n/a" }');"
    md "issue 17's starting point over now (spatial, the default): $(fmt "$ratio" %.3f)."
    md "pbrt-v3 is in neither Debian nor the npm registry, the only sources this machine reaches, so"
    md "pbrt-v3 is not run here. The"
    md "issue measured its starting point's path tracer 1.17x noisier per sample than pbrt-v3 on"
    md "this scene; with the ratio above, ours is about $(fmt "$inferred" %.2f)x pbrt-v3's median error"
    md "(an inference through the issue's figure, not a measurement)."
    md ""
    local v="not measurable here"
    [ -n "$inferred" ] && v="$(goal "$inferred" 1.0001 "<") by inference; pbrt-v3 not on this machine"
    goal_row 3noise "per-sample noise <= pbrt-v3's on the paper's scene (median pixel error, 64 spp)" \
        "ours $s_med; issue 17's start $(fmt "$o_med" %s) ($(fmt "$ratio" %.3f)x ours); with the issue's 1.17, ours about $(fmt "$inferred" %.2f)x pbrt-v3's" \
        "$v"
}

# ======================= 4. memory =======================
# memory_scene FILE: nine sphere casters C0..C8 on a floor before a wall, three
# area lights: 1 + 9 x 11 = 100 layers with every split, 1 + 6 x 4 = 25 with
# six casters split per light.
memory_scene() {
    {
        echo 'LookAt 0 5 -9  0 0.6 0  0 1 0'
        echo 'Camera "perspective" "float fov" 40'
        echo 'Sampler "halton" "integer pixelsamples" 1'
        echo 'Integrator "shadow" "integer maxdepth" 5'
        echo 'WorldBegin'
        local i x z
        for i in 0 1 2; do
            x=$(((i - 1) * 3))
            echo 'AttributeBegin'
            echo "  Translate $x 6 $((i - 1))"
            echo '  Material "none"'
            echo "  AreaLightSource \"diffuse\" \"rgb L\" [$((16 + 4 * i)) 16 $((24 - 4 * i))]"
            echo '  Shape "trianglemesh" "integer indices" [0 1 2 0 2 3]'
            echo '    "point P" [-0.5 0 -0.5  0.5 0 -0.5  0.5 0 0.5  -0.5 0 0.5]'
            echo '    "normal N" [0 -1 0 0 -1 0 0 -1 0 0 -1 0]'
            echo 'AttributeEnd'
        done
        echo 'Material "matte" "rgb Kd" [0.6 0.6 0.6]'
        echo 'Shape "trianglemesh" "integer indices" [0 1 2 0 2 3]'
        echo '  "point P" [-20 0 -20  20 0 -20  20 0 20  -20 0 20]'
        echo 'Shape "trianglemesh" "integer indices" [0 1 2 0 2 3]'
        echo '  "point P" [-20 0 4  20 0 4  20 12 4  -20 12 4]'
        for i in 0 1 2 3 4 5 6 7 8; do
            x=$((i % 3 * 2 - 2)) z=$((i / 3 * 2 - 2))
            echo 'AttributeBegin'
            echo "  Translate $x 0.6 $z"
            echo "  Material \"identifier\" \"string identifier\" \"C$i\" \"string material\" \"matte\""
            echo "    \"rgb Kd\" [0.$((i + 1)) 0.5 0.3]"
            echo '  Shape "sphere" "float radius" 0.6'
            echo 'AttributeEnd'
        done
        echo 'WorldEnd'
    } >"$1"
}

# mem_run TAG ARGS...: one render under /usr/bin/time (MEM_THREADS threads, default 2);
# appends "TAG rss_kb seconds" to $WORK/mem (nothing when the render fails: n/a).
mem_run() {
    local tag=$1
    shift
    if /usr/bin/time -f "%M %e" -o "$WORK/mtime.txt" "$BIN" render "$@" --no-preview --quiet \
        --threads "${MEM_THREADS:-2}" -o "$WORK/m.exr" >/dev/null 2>"$WORK/mem.log"; then
        echo "$tag $(cat "$WORK/mtime.txt")" >>"$WORK/mem"
    else
        say "bench 4: $tag failed: $(grep -v '^Command' "$WORK/mem.log" | tail -1)"
    fi
    rm -f "$WORK/m.exr"
}
mem_kb() { awk -v t="$1" '$1 == t { print $2 }' "$WORK/mem"; }
mib() { awk -v k="${1:-}" 'BEGIN { if (k == "") print "n/a"; else printf "%.1f", k / 1024 }'; }

section_memory() {
    md "## 4. Peak memory against the number of layers"
    md ""
    absent /usr/bin/time && return
    local W=1920 H=1080
    [ "$QUICK" = 1 ] && W=960 H=540
    local SC=$WORK/memory.pbrt
    memory_scene "$SC"
    local L25="--casters C0,C1,C2,C3,C4,C5 --split-lights"
    local L100="--casters C0,C1,C2,C3,C4,C5,C6,C7,C8 --split-lights --split-direct --scattered"
    local AD="--target-noise 0.1 --min-spp 1 --max-spp 2"
    local modes=("path|--integrator path" "path, adaptive|--integrator path $AD"
        "path, --stats|--integrator path --stats $WORK/m.json"
        "bdpt|--integrator bdpt" "bdpt, adaptive|--integrator bdpt $AD")
    local m k
    : >"$WORK/mem"
    say "bench 4: memory"
    for m in "${!modes[@]}"; do
        local a=${modes[$m]#*|}
        mem_run "m${m}_1" "$SC" --plain $a --width $W --height $H --spp 1
        mem_run "m${m}_25" "$SC" $L25 $a --width $W --height $H --spp 1
        mem_run "m${m}_100" "$SC" $L100 $a --width $W --height $H --spp 1
    done
    MEM_THREADS=1 mem_run t1_100 "$SC" $L100 --width $W --height $H --spp 1
    md "A scene of nine sphere casters and three area lights (generated by bench/run.sh) at"
    md "${W}x${H}, 1 spp, 2 threads; peak RSS by \`/usr/bin/time\` (the whole process: scene,"
    md "Embree, film, EXR writer). 1 layer is \`--plain\`; 25 is \`$L25\`; 100 is \`$L100\`."
    md "Adaptive: \`$AD\`. Bytes per pixel per layer: the slope between 1 and 100 layers (what a"
    md "layer costs), and the whole process over pixels x layers at 100 layers. Goal: at most 16."
    md ""
    md "| configuration | 1 layer (MiB) | 25 layers (MiB) | 100 layers (MiB) | slope 1-100 (B/px/layer) | whole / (px x 100) (B) | goal |"
    md "|---|---:|---:|---:|---:|---:|---|"
    local px=$((W * H))
    for m in "${!modes[@]}"; do
        local r1 r25 r100 slope whole
        r1=$(mem_kb "m${m}_1")
        r25=$(mem_kb "m${m}_25")
        r100=$(mem_kb "m${m}_100")
        slope=$(awk -v a="$r1" -v b="$r100" -v px=$px 'BEGIN { if (a != "" && b != "") printf "%.1f", (b - a) * 1024 / px / 99 }')
        whole=$(awk -v b="$r100" -v px=$px 'BEGIN { if (b != "") printf "%.1f", b * 1024 / px / 100 }')
        md "| ${modes[$m]%%|*} | $(mib "$r1") | $(mib "$r25") | $(mib "$r100") | $(fmt "$slope" %s) | $(fmt "$whole" %s) | $(goal "$whole" 16.0001 "<") |"
    done
    md ""
    local d2
    d2=$(awk -v a="$(mem_kb t1_100)" -v b="$(mem_kb m0_100)" 'BEGIN { if (a != "" && b != "") printf "%.1f", (b - a) / 1024 }')
    md "The second thread's extra memory at 100 layers (path): $(fmt "$d2" %s) MiB (per-thread"
    md "buffers are per sample, not per pixel)."
    md ""
    md "Before issue 17 a layer cost 36.4 bytes per pixel (this section, shadow.pbrt with"
    md "\`--stats\`): the film (12 B of RGB sums, 12 more of squares with \`--stats\` or adaptive"
    md "sampling) and a resolved float copy of every layer (12 B) for the EXR writer. Now the EXR is"
    md "written 16 scanlines at a time from the film (\`exr_write_rows\`), checkpoints stream the"
    md "sums, and squares are kept only for the layers the stopping rule judges (the image and each"
    md "\`Shadow.<caster>\`). bdpt adds light-tracing splat sums, 3 x int64 per pixel (24 B: atomic"
    md "fixed point, so that images do not depend on the thread count), but only for the layers"
    md "light tracing can reach: at 100 layers 10 keep them (the main layer and each"
    md "\`Scattered.<caster>\`), at 25 only the main layer (docs/NOTES.md, \"bdpt's light-tracing"
    md "splats\"). n/a: the render failed (its message is on the bench's stderr)."
    md ""
    if command -v gnuplot >/dev/null; then
        : >"$WORK/plot_m.dat"
        for k in 1 25 100; do
            printf '%s %s %s %s\n' "$k" "$(mib "$(mem_kb "m0_$k")")" "$(mib "$(mem_kb "m1_$k")")" \
                "$(mib "$(mem_kb "m3_$k")")" | sed 's/n\/a/NaN/g' >>"$WORK/plot_m.dat"
        done
        gnuplot <<EOF 2>>"$WORK/gp.log" && md "![memory](bench-memory.png)" && md ""
set terminal pngcairo size 720,400 font ',11'
set output '$PLOTDIR/bench-memory.png'
set title 'Peak resident memory at ${W}x${H}'
set xlabel 'layers in the EXR'; set ylabel 'MiB'; set grid; set key top left
plot '$WORK/plot_m.dat' u 1:2 w lp pt 7 t 'path', '' u 1:3 w lp pt 5 t 'path, adaptive', '' u 1:4 w lp pt 9 t 'bdpt', $px * 16 / 1048576.0 * x w l dt 2 t '16 B/px/layer'
EOF
    fi
    BIG_CELLS="" BIG_WORST=""
    section_memory_big "$SC" "$L100"
    local w0 w3 v
    w0=$(awk -v b="$(mem_kb m0_100)" -v px=$px 'BEGIN { if (b != "") printf "%.1f", b * 1024 / px / 100 }')
    w3=$(awk -v b="$(mem_kb m3_100)" -v px=$px 'BEGIN { if (b != "") printf "%.1f", b * 1024 / px / 100 }')
    v=$(awk -v a="${w0:-99}" -v b="${w3:-99}" 'BEGIN { print (a > b ? a : b) }')
    v=$(goal "$v" 16.0001 "<")
    if [ -n "$BIG_WORST" ]; then
        [ "$BIG_WORST" -gt 0 ] && [ "$BIG_WORST" -lt 15625000 ] || v="**missed**"
    fi
    goal_row 4mem "<= 16 B per pixel per layer at peak; 3840x2160 x 100 layers within 16 GB" \
        "${W}x${H}, 100 layers, whole process: path $(fmt "$w0" %s) B, bdpt $(fmt "$w3" %s) B; 3840x2160: ${BIG_CELLS:-not rendered}" \
        "$v"
}

# The production frame of issue 17: 3840x2160 with 100 layers at 1 spp, once, under
# /usr/bin/time -v. With BENCH_BIG=1, or in a full (not quick) run, and only with room for
# it: about 16 GB of memory and as much disk for the EXR (deleted afterwards).
section_memory_big() {
    local SC=$1 L100=$2 W=3840 H=2160
    local big=${BENCH_BIG:-}
    if [ -z "$big" ]; then
        big=1
        [ "$QUICK" = 1 ] && big=0
    fi
    [ "$big" = 1 ] || return 0
    local avail disk
    avail=$(awk '/MemAvailable/ { print $2 }' /proc/meminfo)
    disk=$(df -Pk "$WORK" | awk 'NR == 2 { print $4 }')
    md "### 3840x2160, 100 layers"
    md ""
    if [ "${avail:-0}" -lt 17000000 ] || [ "${disk:-0}" -lt 16000000 ]; then
        md "Not rendered: $((${avail:-0} / 1024)) MiB of memory and $((${disk:-0} / 1024)) MiB of disk"
        md "free (it needs about 16 GB of each)."
        md ""
        return 0
    fi
    local integ out=$WORK/big.exr tv=$WORK/big-time.txt worst=0 failed=0 cells=""
    for integ in path bdpt; do
        say "bench 4: the 3840x2160 frame with 100 layers ($integ)"
        /usr/bin/time -v -o "$tv" "$BIN" render "$SC" $L100 --integrator $integ --width $W \
            --height $H --spp 1 --threads 2 --no-preview --quiet -o "$out" >/dev/null 2>"$WORK/big.log"
        local rc=$? rss wall size
        rss=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$tv")
        wall=$(awk -F': ' '/Elapsed \(wall clock\)/ { print $2 }' "$tv")
        size=$(stat -c %s "$out" 2>/dev/null || echo 0)
        rm -f "$out"
        [ "$rc" = 0 ] || rss=0
        md "\`render $L100 --integrator $integ --width $W --height $H --spp 1 --threads 2\` on the"
        md "scene above: exit status $rc, peak RSS **$(awk -v k="${rss:-0}" 'BEGIN { printf "%.2f GiB", k / 1048576 }')**"
        md "($(awk -v k="${rss:-0}" -v px=$((W * H)) 'BEGIN { printf "%.1f", k * 1024 / px / 100 }') bytes per pixel per layer, whole process), wall time $wall,"
        md "EXR $(awk -v b="$size" 'BEGIN { printf "%.2f GiB", b / 1073741824 }'). Goal, within 16 GB:"
        md "$(goal "$(awk -v k="${rss:-0}" 'BEGIN { print k * 1024 / 1e9 }')" 16.0001 "<")."
        md ""
        if [ "${rss:-0}" -le 0 ]; then failed=1; elif [ "$rss" -gt "$worst" ]; then worst=$rss; fi
        cells="$cells${cells:+; }$integ $(awk -v k="${rss:-0}" 'BEGIN { printf "%.2f GiB", k / 1048576 }')"
    done
    [ "$failed" = 1 ] && worst=-1
    BIG_CELLS=$cells
    BIG_WORST=$worst
}

# ======================= 5. adaptive sampling =======================
# Not one of the performance goals: the savings of --target-noise at equal
# noise (long-renders issue), measured where the tail of the noise is, with
# independent seeds against an independent high-spp reference.
section_adaptive() {
    md "## 5. Adaptive sampling: samples saved at equal noise"
    md ""
    absent "$SHADOW" "$WORK/pixelnoise" && return
    local W=96 H=54 K=16 RSPP=16384 V=0.1 MAX=1024 sd n
    [ "$QUICK" = 1 ] && K=8 RSPP=4096
    local C="--width $W --height $H --threads 2 --quiet --no-preview"
    local dir=$WORK/adaptive
    mkdir -p "$dir"
    say "bench 5: references (2 x $RSPP spp)"
    for sd in 1000001 1000002; do
        "$BIN" render "$SHADOW" $C --spp $RSPP --seed $sd -o "$dir/ref_$sd.exr"
    done
    say "bench 5: adaptive and uniform renders, $K seeds each"
    for sd in $(seq "$K"); do
        "$BIN" render "$SHADOW" $C --target-noise $V --min-spp 16 --max-spp $MAX --seed "$sd" \
            -o "$dir/adaptive_$sd.exr"
        for n in 256 512 1024 2048; do
            "$BIN" render "$SHADOW" $C --spp $n --seed "$sd" -o "$dir/uniform${n}_$sd.exr"
        done
    done
    local refs="$dir/ref_1000001.exr $dir/ref_1000002.exr"
    "$WORK/pixelnoise" $V $refs "$dir"/adaptive_*.exr >"$dir/adaptive.txt"
    : >"$dir/uniform.txt"
    for n in 256 512 1024 2048; do
        echo "$n $("$WORK/pixelnoise" $V $refs "$dir"/uniform${n}_*.exr)" >>"$dir/uniform.txt"
    done
    md "shadow.pbrt (its casters), ${W}x${H}; \`--target-noise $V --min-spp 16 --max-spp $MAX\`"
    md "against uniform sampling, $K seeds of each. Noise per pixel: the RMS error over the seeds"
    md "against two independent ${RSPP}-spp references (their own variance subtracted), relative as"
    md "the criterion says (the image to |I|, each shadow layer to |I| + |S|; denominators at least"
    md "1e-3 x the image mean), the largest over the pixel's layers, in units of V. Uniform spp at"
    md "equal noise: log-log interpolation between the uniform rows (extrapolated past them)."
    md ""
    md "| configuration | samples per render | worst pixel | 99th percentile | 99.9th percentile |"
    md "|---|---:|---:|---:|---:|"
    local px=$((W * H)) row
    read -r _ as _ aw _ a99 _ a999 <"$dir/adaptive.txt"
    md "| adaptive | $(fmt "$as" %.0f) ($(awk -v s="$as" -v p=$px 'BEGIN { printf "%.0f", s / p }') spp on average) | $(fmt "$aw" %.2f) | $(fmt "$a99" %.2f) | $(fmt "$a999" %.2f) |"
    while read -r row; do
        set -- $row
        md "| uniform $1 spp | $(fmt "$3" %.0f) | $(fmt "$5" %.2f) | $(fmt "$7" %.2f) | $(fmt "$9" %.2f) |"
    done <"$dir/uniform.txt"
    md ""
    # spp_at COLUMN NOISE: uniform spp with that noise (log-log, end segments extended).
    spp_at() {
        awk -v col="$1" -v e="$2" '{ x[NR] = log($1); y[NR] = log($col > 0 ? $col : 1e-12) }
            END { le = log(e > 0 ? e : 1e-12)
                  for (i = 1; i < NR; i++)
                      if ((y[i] - le) * (y[i + 1] - le) <= 0 && y[i] != y[i + 1]) {
                          print exp(x[i] + (le - y[i]) / (y[i + 1] - y[i]) * (x[i + 1] - x[i])); exit }
                  i = le > y[1] ? 1 : NR - 1
                  s = (y[i + 1] - y[i]) / (x[i + 1] - x[i]); if (s > -0.5) s = -0.5
                  j = le > y[1] ? 1 : NR
                  print exp(x[j] + (le - y[j]) / s) }' "$dir/uniform.txt"
    }
    local uw u99 u999
    uw=$(spp_at 5 "$aw")
    u99=$(spp_at 7 "$a99")
    u999=$(spp_at 9 "$a999")
    saving() { awk -v u="$1" -v p=$px -v s="$as" 'BEGIN { if (s > 0) printf "%.2f", u * p / s }'; }
    md "| at equal noise | worst pixel | 99th percentile | 99.9th percentile |"
    md "|---|---:|---:|---:|"
    md "| uniform spp needed | $(fmt "$uw" %.0f) | $(fmt "$u99" %.0f) | $(fmt "$u999" %.0f) |"
    md "| samples saved by adaptive sampling | **$(saving "$uw")x** | $(saving "$u99")x | $(saving "$u999")x |"
    md ""
    md "The worst pixels are caustic pixels in the Glass sphere's shadow, whose error comes from"
    md "single rare samples (uniform's worst value falls as 1/spp, as one sample's does); they"
    md "reach the $MAX-spp cap, so at the worst pixel uniform sampling needs the cap everywhere."
    md "The percentiles are less tied to the cap but noisier to measure (a few seeds with a"
    md "firefly dominate them); \`--max-spp\` higher than $MAX saves more at the worst pixel."
    md ""
}

# ======================= 7. MPI =======================
# Strong scaling on this machine (1 rank x 2 threads against 2 ranks x 1
# thread), the bytes each rank sends, rank 0's time per tile, and from those
# the estimate for a film frame on big clusters.
section_mpi() {
    md "## 7. One frame over MPI ranks"
    md ""
    if ! command -v mpirun >/dev/null; then
        md "(mpirun is absent: not measured.)"
        md ""
        return
    fi
    local W=320 SPP=64 r
    [ "$QUICK" = 1 ] && W=160 SPP=32
    local scene=scenes/demo.pbrt
    local C="$scene --width $W --spp $SPP --seed 1 --split-lights --no-preview"
    local M="mpirun --allow-run-as-root --oversubscribe --mca btl self,vader --mca pml ob1"
    M="$M --mca btl_vader_single_copy_mechanism none --mca oob_tcp_if_include lo"
    local out=$WORK/mpi
    mkdir -p "$out"
    : >"$out/times"
    say "bench 6: MPI, $REPEATS repeats"
    for r in $(seq "$REPEATS"); do
        local t0 t1 t2
        t0=$(date +%s.%N)
        "$BIN" render $C --threads 2 -o "$out/one.exr" --stats "$out/one.json" 2>"$out/one.log"
        t1=$(date +%s.%N)
        $M -n 2 "$BIN" render $C --threads 1 -o "$out/two.exr" --stats "$out/two.json" \
            2>"$out/two.log" >/dev/null
        t2=$(date +%s.%N)
        echo "$r $(jnum seconds "$out/one.json") $(jnum seconds "$out/two.json")" \
            "$(awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN { print b - a, c - b }')" >>"$out/times"
    done
    local sent tiles serve layers
    local mpis
    sent=$(sed -n 's/.*bytes of tiles sent: \(.*\); rank 0 served.*/\1/p' "$out/two.log")
    tiles=$(sed -n 's/.*rank 0 served \([0-9]*\) tiles: .*/\1/p' "$out/two.log")
    serve=$(sed -n 's/.*tiles: \([0-9.]*\) s copying.*/\1/p' "$out/two.log")
    mpis=$(sed -n 's/.*copying states, \([0-9.]*\) s in MPI.*/\1/p' "$out/two.log")
    layers=$(grep -c '{"name":' "$out/one.json")
    local ratio wratio sps
    ratio=$(awk '{ if ($2 > 0) print $3 / $2 }' "$out/times" | median)
    wratio=$(awk '{ if ($4 > 0) print $5 / $4 }' "$out/times" | median)
    sps=$(jnum samples_per_second "$out/one.json")
    md "scenes/demo.pbrt, ${W} px wide, $SPP spp, --split-lights ($layers layers), $REPEATS repeats"
    md "interleaved; median of the per-repeat ratios. Render time: the passes (--stats seconds);"
    md "wall: the whole command, with mpirun's start and the scene load on every rank."
    md ""
    md "| 2 ranks x 1 thread / 1 rank x 2 threads | render time | wall time |"
    md "|---|---:|---:|"
    md "| ratio | $(fmt "$ratio" %.3f) | $(fmt "$wratio" %.3f) |"
    md ""
    # bdpt: light-tracing splats land anywhere; each rank's are sent to rank 0 at the end.
    local BSPP=8
    local B="$scene --width $W --spp $BSPP --seed 1 --integrator bdpt --split-lights --no-preview"
    : >"$out/btimes"
    for r in $(seq "$REPEATS"); do
        "$BIN" render $B --threads 2 -o "$out/bone.exr" --stats "$out/bone.json" 2>"$out/bone.log"
        $M -n 2 "$BIN" render $B --threads 1 -o "$out/btwo.exr" --stats "$out/btwo.json" \
            2>"$out/btwo.log" >/dev/null
        echo "$r $(jnum seconds "$out/bone.json") $(jnum seconds "$out/btwo.json")" >>"$out/btimes"
    done
    local bsent bratio
    bsent=$(sed -n 's/.*bytes of tiles sent: \(.*\); rank 0 served.*/\1/p' "$out/btwo.log")
    bratio=$(awk '{ if ($2 > 0) print $3 / $2 }' "$out/btimes" | median)
    md "bdpt (\`--integrator bdpt --split-lights\`, $BSPP spp, same size): render-time ratio"
    md "$(fmt "$bratio" %.3f) (2 ranks x 1 thread / 1 rank x 2 threads, median of $REPEATS); bytes each"
    md "rank sent: ${bsent:-n/a}; rank 1's include its splat sums (24 bytes per layer and pixel,"
    md "sent once at the end here, and before every checkpoint). (test_mpi checks that bdpt"
    md "images over 1, 2 and 3 ranks are bit-identical to the single-process render.)"
    md ""
    md "Bytes of tiles each rank sent for the frame (with sums of squares, for --stats): ${sent:-n/a} (rank 0 hands tiles out"
    md "with their state, the other rank sends them back rendered; every pass moves every tile"
    md "it renders twice). Rank 0's main thread took ${tiles:-n/a} tiles back: ${serve:-n/a} s copying"
    md "states out of and into the film (the merge), ${mpis:-n/a} s in the MPI calls (waits for"
    md "the other rank's progress included: 3 busy threads on 2 cores). (test_mpi checks that"
    md "such images are bit-identical.)"
    md ""
    # The estimate: 1920x1080, 10 layers (31 floats a pixel, no squares), 1024 spp.
    local per_tile_s bytes_tile
    per_tile_s=$(awk -v s="${serve:-0}" -v t="${tiles:-0}" -v b="${sent:-}" 'BEGIN {
        if (t > 0) print s / t; else print "" }')
    md "### On paper: 1920x1080, 10 layers, 1024 spp, on 64 and 1024 ranks of 16 cores"
    md ""
    awk -v pt="${per_tile_s:-0}" -v sps="${sps:-0}" -v tbm="$((256 * (5 + 4 * (1 + 6 * layers))))" 'BEGIN {
        tiles = 120 * 68; stride = 1 + 3 * 10; tb = 256 * (4 + 1 + 4 * stride)
        passes = 11                               # targets 1, 2, 4, ..., 1024
        traffic = tiles * passes * tb             # into rank 0, and as much out
        samples = 1920 * 1080 * 1024
        # samples/s of one core, from the 2-thread render here (threads scale about linearly)
        core = sps / 2
        # rank 0 per tile, scaled from the measured tile size to this one (copy-bound)
        printf "| | 64 ranks x 16 cores | 1024 ranks x 16 cores |\n|---|---:|---:|\n"
        printf "| tiles (16x16) per pass | %d | %d |\n", tiles, tiles
        printf "| threads | 1024 | 16384 |\n"
        printf "| tiles per thread per pass | %.1f | %.2f (half the threads idle) |\n", tiles / 1024, tiles / 16384
        printf "| bytes per tile state | %d | %d |\n", tb, tb
        printf "| traffic into rank 0 per frame (11 passes) | %.2f GB | %.2f GB |\n", traffic / 1e9, traffic / 1e9
        pt10 = pt * tb / tbm
        printf "| rank 0 merge (copies), %.1f us per tile measured here, %.1f us at this size | %.2f s | %.2f s |\n", pt * 1e6, pt10 * 1e6, tiles * passes * pt10, tiles * passes * pt10
        if (core > 0) {
            c64 = samples / (core * 1024); c1k = samples / (core * fmin(16384, tiles))
            printf "| compute at %.2f M samples/s per core | %.0f s | %.0f s (8160 busy threads) |\n", core / 1e6, c64, c1k
        }
    }
    function fmin(a, b) { return a < b ? a : b }' >>"$MD"
    md ""
    md "The merge time per tile is measured with this run's tiles ($layers layers) and scaled to"
    md "10 layers by the bytes copied (twice per tile and pass: out and back). What limits the"
    md "scaling and what would change:"
    md ""
    md "- **Tile count.** 8160 tiles per pass keep 1024 threads busy (8 each, so the last tile of"
    md "  a pass leaves at most one tile's time idle), but not 16384: half of 1024 x 16 cores"
    md "  would wait. Smaller tiles (8x8: 32640) or splitting a tile's samples over ranks (the"
    md "  --sample-range sums, added in index order at rank 0, exact only up to rounding) are"
    md "  needed there."
    md "- **Traffic.** Every pass sends every tile's state out and back (the GB in the table, each"
    md "  way): over 10 GbE about 2.5 s, small against the compute, but it all goes through"
    md "  rank 0's link. Keeping a tile on the rank that rendered it in the previous pass"
    md "  (affinity) and sending the state only when work moves, and the sums only once at the"
    md "  end, would remove most of it; so would fewer passes (no checkpoint or time budget:"
    md "  one pass to the full spp)."
    md "- **Rank 0's serving** is serial: its per-tile time (copies plus the MPI calls) times 90k"
    md "  tile-passes is a floor of the frame time, and the serving thread takes a core from"
    md "  rendering."
    md "  Per-host leaders (a two-level hand-out) would divide it by the host count."
    md "- **Memory.** Every rank holds a whole film (0.26 GB here, 0.51 GB with sums of squares);"
    md "  ranks other than 0 need only the tiles in flight."
    md "- **bdpt's splats.** Every rank holds the frame's splat sums (24 bytes per layer and pixel:"
    md "  0.50 GB at 1920x1080 with 10 layers) and sends them to rank 0 at the end and before each"
    md "  checkpoint: 32 GB into rank 0 from 64 ranks (26 s over 10 GbE), 510 GB from 1024 (7 min),"
    md "  each time. A tree reduction (MPI_Reduce with MPI_SUM over int64: exact in any order,"
    md "  log2 K steps of 0.5 GB, about 1 GB per link) or sending only the non-zero chunks would"
    md "  be needed at 1024 ranks; rank 0 also adds them serially (one int64 addition per value)."
    md ""
}

want 1 && section_overhead
want 2 && section_naive
want 3 && section_rays
want 4 && section_memory
want 5 && section_adaptive

# ======================= 6. bidirectional path tracing =======================
# ratio2 A B: A / B with two decimals, n/a when B is not positive.
ratio2() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "n/a" }'; }

# Equal-time error of every layer of bdpt and path against a bdpt reference of
# many samples (another seed), over the whole image and over the pixels where
# the camera sees rough surfaces only (bench/firsthit).

section_bdpt() {
    md "## 6. Bidirectional path tracing against the path tracer, every layer"
    md ""
    absent "$SHADOW" "$WORK/exrerr" && return
    local CAUSTIC=bench/scenes/caustic_layers.pbrt
    local times="1 2 4" RSPP_C=2048 RSPP_S=1024 W=96 H=54 i t sc L
    [ "$QUICK" = 1 ] && times="1 2" RSPP_C=512 RSPP_S=256
    local dir=$WORK/bdpt
    mkdir -p "$dir"
    : >"$dir/plot.dat"
    md "Error of every layer against a bdpt render of many samples (another seed), equal time"
    md "(\`--time\`, 2 threads), both scenes with their casters. Efficiency = 1 / (MSE x time); the"
    md "ratio is bdpt's over path's at the same time budget (goal: >= 4 for the main layer and"
    md "Shadow.Glass). p99: the 99th percentile over pixels of the squared error; top1: the share of"
    md "the squared error in the worst 1% of the pixels (fireflies). rough / specular: the MSE over"
    md "the pixels where the camera sees only rough surfaces, and over those where it sees a specular"
    md "surface or a light (\`bench/firsthit\`, 16 rays per pixel), and the efficiency over each: light"
    md "tracing can help only the rough ones; what is seen through glass or in a mirror only s = 0"
    md "samples, in both integrators."
    md ""
    md "| scene | layer | seconds | path MSE | bdpt MSE | path p99 | bdpt p99 | path top1 | bdpt top1 | efficiency bdpt / path | path rough | bdpt rough | efficiency rough | efficiency specular |"
    md "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    for sc in caustic shadow; do
        local f opts rspp layers opts_wh
        if [ "$sc" = caustic ]; then
            f=$CAUSTIC opts="--width 64 --height 64" rspp=$RSPP_C layers="main Shadow.Glass Shadow.Ball"
            opts_wh="64 64"
        else
            f=$SHADOW opts="--width $W --height $H" rspp=$RSPP_S opts_wh="$W $H"
            layers="main Shadow.Glass Shadow.Mirror Shadow.Plastic"
        fi
        local C="$opts --threads 2 --quiet --no-preview" mask=$dir/${sc}.mask
        "$WORK/firsthit" "$f" $opts_wh "$mask" >"$dir/${sc}_mask.txt" || mask=""
        say "bench 6: $sc reference (bdpt, $rspp spp)"
        "$BIN" render "$f" $C --integrator bdpt --spp $rspp --seed 99 -o "$dir/${sc}_ref.exr"
        for t in $times; do
            for i in path bdpt; do
                "$BIN" render "$f" $C --integrator $i --time $t --seed 5 -o "$dir/${sc}_${i}_$t.exr"
            done
            for L in $layers; do
                local ep eb mp mb pp pb tp tb eff
                ep=$("$WORK/exrerr" "$dir/${sc}_path_$t.exr" "$dir/${sc}_ref.exr" "$L" $mask)
                eb=$("$WORK/exrerr" "$dir/${sc}_bdpt_$t.exr" "$dir/${sc}_ref.exr" "$L" $mask)
                mp=$(echo "$ep" | awk '{print $2}') pp=$(echo "$ep" | awk '{print $4}')
                mb=$(echo "$eb" | awk '{print $2}') pb=$(echo "$eb" | awk '{print $4}')
                tp=$(echo "$ep" | awk '{print $8}') tb=$(echo "$eb" | awk '{print $8}')
                local dp db sp sb
                dp=$(echo "$ep" | awk '{print $10}') db=$(echo "$eb" | awk '{print $10}')
                sp=$(echo "$ep" | awk '{print $12}') sb=$(echo "$eb" | awk '{print $12}')
                eff=$(awk -v a="$mp" -v b="$mb" 'BEGIN { if (b > 0) printf "%.2f", a / b; else print "n/a" }')
                md "| $sc | $L | $t | $mp | $mb | $pp | $pb | $tp | $tb | $eff | $dp | $db | $(ratio2 "$dp" "$db") | $(ratio2 "$sp" "$sb") |"
                echo "$sc $L $t $mp $mb" >>"$dir/plot.dat"
            done
        done
    done
    md ""
    # Equal spp, interleaved repeats: path, bdpt with the scene's casters, bdpt with none; the
    # renders' own seconds (--stats), without the process's start-up.
    md "Equal spp (64), 2 threads, render seconds (\`--stats\`), median of $REPEATS interleaved repeats:"
    md ""
    md "| scene | path s | bdpt s | bdpt, no casters s | bdpt samples/s over path's | casters' overhead in bdpt (spread) |"
    md "|---|---|---|---|---|---|"
    for sc in caustic shadow; do
        local f opts r
        if [ "$sc" = caustic ]; then f=$CAUSTIC opts="--width 64 --height 64"; else
            f=$SHADOW opts="--width $W --height $H"; fi
        local C="$f $opts --threads 2 --quiet --spp 64"
        for r in $(seq "$REPEATS"); do
            run_render "b6p_$sc" "$r" $C --integrator path -o "$dir/${sc}_p64_$r.exr"
            run_render "b6b_$sc" "$r" $C --integrator bdpt -o "$dir/${sc}_b64_$r.exr"
            run_render "b6n_$sc" "$r" $C --integrator bdpt --casters "" -o "$dir/sp.exr"
        done
        md "| $sc | $(fmt "$(med "b6p_$sc" 3)" %.2f) | $(fmt "$(med "b6b_$sc" 3)" %.2f) | $(fmt "$(med "b6n_$sc" 3)" %.2f) | $(fmt "$(ratio_med "b6p_$sc" "b6b_$sc")" %.2f) | $(fmt "$(ratio_med "b6b_$sc" "b6n_$sc")" %.3f) ($(spread "b6b_$sc" "b6n_$sc")) |"
    done
    md ""
    md "Goal for the overhead of the casters (3 on shadow.pbrt, 2 on the caustic scene) in bdpt: < 1.10."
    md ""
    # The same efficiency from equal-spp renders: the MSE of the first repeat's 64-spp images
    # against the reference, times the median render seconds (less sensitive to the machine's
    # load than equal-time renders, whose sample counts follow it).
    md "Efficiency from the equal-spp renders (64 spp, MSE of repeat 1 x median render seconds):"
    md ""
    md "| scene | layer | path MSE | bdpt MSE | MSE path / bdpt | efficiency bdpt / path | rough: MSE path / bdpt | rough: efficiency | specular: MSE path / bdpt |"
    md "|---|---|---|---|---|---|---|---|---|"
    for sc in caustic shadow; do
        local layers tp tb
        [ "$sc" = caustic ] && layers="main Shadow.Glass Shadow.Ball" ||
            layers="main Shadow.Glass Shadow.Mirror Shadow.Plastic"
        tp=$(med "b6p_$sc" 3) tb=$(med "b6b_$sc" 3)
        for L in $layers; do
            local ep eb mp mb dp db sp sb mask=$dir/${sc}.mask
            [ -s "$mask" ] || mask=""
            ep=$("$WORK/exrerr" "$dir/${sc}_p64_1.exr" "$dir/${sc}_ref.exr" "$L" $mask)
            eb=$("$WORK/exrerr" "$dir/${sc}_b64_1.exr" "$dir/${sc}_ref.exr" "$L" $mask)
            mp=$(echo "$ep" | awk '{print $2}') mb=$(echo "$eb" | awk '{print $2}')
            dp=$(echo "$ep" | awk '{print $10}') db=$(echo "$eb" | awk '{print $10}')
            sp=$(echo "$ep" | awk '{print $12}') sb=$(echo "$eb" | awk '{print $12}')
            md "| $sc | $L | $mp | $mb | $(ratio2 "$mp" "$mb") | $(awk -v a="$mp" -v b="$mb" -v x="$tp" -v y="$tb" 'BEGIN { if (b > 0 && y > 0) printf "%.2f", a * x / (b * y) }') | $(ratio2 "$dp" "$db") | $(awk -v a="$dp" -v b="$db" -v x="$tp" -v y="$tb" 'BEGIN { if (b > 0 && y > 0) printf "%.2f", a * x / (b * y) }') | $(ratio2 "$sp" "$sb") |"
        done
    done
    md ""
    if command -v gnuplot >/dev/null && [ -s "$dir/plot.dat" ]; then
        gnuplot <<EOF 2>>"$WORK/gp.log" && md "![bdpt](bench-bdpt.png)" && md ""
set terminal pngcairo size 900,420 font ',11'
set output '$PLOTDIR/bench-bdpt.png'
set multiplot layout 1,2
set xlabel 'seconds'; set ylabel 'MSE against the reference'
set logscale xy; set grid; set key bottom left font ',9'
set title 'main layer: path vs bdpt'
plot '< grep "^caustic main" $dir/plot.dat' u 3:4 w lp lc rgb '#3b6fb6' t 'caustic, path', \
     '' u 3:5 w lp lc rgb '#e07b39' t 'caustic, bdpt', \
     '< grep "^shadow main" $dir/plot.dat' u 3:4 w lp dt 2 lc rgb '#3b6fb6' t 'shadow.pbrt, path', \
     '' u 3:5 w lp dt 2 lc rgb '#e07b39' t 'shadow.pbrt, bdpt'
set title 'Shadow.Glass: path vs bdpt'
plot '< grep "^caustic Shadow.Glass" $dir/plot.dat' u 3:4 w lp lc rgb '#3b6fb6' t 'caustic, path', \
     '' u 3:5 w lp lc rgb '#e07b39' t 'caustic, bdpt', \
     '< grep "^shadow Shadow.Glass" $dir/plot.dat' u 3:4 w lp dt 2 lc rgb '#3b6fb6' t 'shadow.pbrt, path', \
     '' u 3:5 w lp dt 2 lc rgb '#e07b39' t 'shadow.pbrt, bdpt'
unset multiplot
EOF
    fi
}
want 6 && section_bdpt
want 7 && section_mpi

# ======================= 8. against Cycles =======================
# bench/cycles.sh: the scenes rebuilt in Blender, equal-error efficiency.
if want 8; then
    say "bench 8: against Cycles"
    BENCH_BUILD=$BUILD BENCH_QUICK=$QUICK bash bench/cycles.sh "$WORK/cycles.md" "$PLOTDIR"
    cat "$WORK/cycles.md" >>"$MD" 2>/dev/null
fi

# ======================= the report =======================
cpu=$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -1)
cores=$(nproc 2>/dev/null)
{
    echo "# Benchmarks"
    echo ""
    echo "Generated by \`make bench\` (bench/run.sh$([ "$QUICK" = 1 ] && echo ", BENCH_QUICK=1")) on $(date -u '+%Y-%m-%d %H:%M UTC');"
    echo "benchmarks are not tests and never fail CI. Re-run on a quiet machine: every ratio"
    echo "below compares configurations measured interleaved in the same run."
    echo ""
    echo "| machine | |"
    echo "|---|---|"
    echo "| CPU | ${cpu:-unknown} ($cores cores) |"
    echo "| kernel | $(uname -sr) |"
    echo "| compiler | $(gcc --version 2>/dev/null | head -1) |"
    echo "| Embree | $(dpkg-query -W -f='${Version}' libembree3-3 2>/dev/null || echo unknown) |"
    echo "| load average at start / end | $LOAD0 / $(cut -d' ' -f1-3 /proc/loadavg) |"
    echo "| repeats | $REPEATS; total $(($(date +%s) - T0)) s |"
    echo ""
    if [ -s "$GOALS" ]; then
        echo "**Issue 17's goals in this run** (sections 8, 3, 3b and 4 below):"
        echo ""
        echo "| goal | measured | verdict |"
        echo "|---|---|---|"
        sort "$GOALS" | sed 's/^[^|]*//'
        echo ""
    fi
    cat "$MD"
    [ -f bench/NOTES.md ] && cat bench/NOTES.md
} >"$WORK/final.md"
mkdir -p "$(dirname "$REPORT")"
cp "$WORK/final.md" "$REPORT"
cat "$MD"
say "bench: wrote $REPORT in $(($(date +%s) - T0)) s"
exit 0
