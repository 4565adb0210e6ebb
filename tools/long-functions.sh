#!/bin/sh
# Lists the functions in SRC_DIR (default src) longer than LIMIT lines
# (default 100), body braces included, longest first, and marks with
# "NO REASON" those without a comment right above their signature (STYLE: a
# function that long says why above it).
# A body starts with "{" in column 0 and ends with "}" in column 0 (the
# layout .clang-format gives). Exit status 1 when one has no reason.
# usage: long-functions.sh [SRC_DIR [LIMIT]]
src=${1:-src}
limit=${2:-100}
out=$(for f in "$src"/*/*.c; do
    awk -v file="$f" -v limit="$limit" '
        /^\{/ { start = NR; name = sig; why = sig_commented }
        /^\}/ && start {
            n = NR - start + 1
            if (n > limit)
                printf "%5d %s:%d: %s%s\n", n, file, start, name, why ? "" : "  NO REASON"
            start = 0
        }
        /^[A-Za-z_]/ && !/^\{/ { if (!in_sig) { sig = $0; sig_commented = (last ~ /\*\/[ \t]*$/) } in_sig = 1 }
        !/^[A-Za-z_ ]/ || /^$/ { in_sig = 0 }
        { if ($0 !~ /^[ \t]/ || $0 ~ /\*\/[ \t]*$/) last = $0 }
    ' "$f"
done | sort -rn)
[ -n "$out" ] && echo "$out"
case $out in *"NO REASON"*) exit 1 ;; esac
exit 0
