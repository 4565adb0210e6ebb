#!/bin/sh
# Lists the functions in SRC_DIR (default src) longer than LIMIT lines
# (default 100), body braces included, with their length, longest first.
# A function's body starts with "{" in column 0 and ends with "}" in column 0
# (the layout .clang-format gives). STYLE: such a function needs the reason
# for its length written in the comment above it.
# usage: long-functions.sh [SRC_DIR [LIMIT]]
src=${1:-src}
limit=${2:-100}
for f in "$src"/*/*.c; do
    awk -v file="$f" -v limit="$limit" '
        /^\{/ { start = NR; name = prev }
        /^\}/ && start { n = NR - start + 1; if (n > limit) printf "%5d %s:%d: %s\n", n, file, start, name; start = 0 }
        /^[A-Za-z_]/ { if ($0 !~ /^\{/) prev = $0 }
    ' "$f"
done | sort -rn
