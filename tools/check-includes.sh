#!/bin/sh
# Checks the layering of src/ (docs/ARCHITECTURE.md): a file in a folder may
# include headers of its own folder and of the folders listed below it, never
# of a folder above. Every project include must name its folder.
# usage: check-includes.sh SRC_DIR
set -u
src=${1:-src}
# Lowest first; a folder may include any folder at or before its place.
order="base io pbrt scene shading load trace layers render tools cli"
rank() {
    i=0
    for f in $order; do
        [ "$f" = "$1" ] && { echo $i; return; }
        i=$((i + 1))
    done
    echo -1
}
bad=0
for file in "$src"/*/*.c "$src"/*/*.h; do
    dir=$(basename "$(dirname "$file")")
    r=$(rank "$dir")
    if [ "$r" -lt 0 ]; then
        echo "$file: folder '$dir' has no place in the layering"
        bad=1
        continue
    fi
    # Lines of the form #include "x/y.h" (system headers use <>).
    grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$file" | while IFS= read -r line; do
        n=${line%%:*}
        inc=$(echo "$line" | sed 's/.*include[[:space:]]*"\([^"]*\)".*/\1/')
        case $inc in
        */*) ;;
        *) echo "$file:$n: include \"$inc\" does not name its folder"; echo x; continue ;;
        esac
        idir=${inc%%/*}
        ir=$(rank "$idir")
        if [ "$ir" -lt 0 ]; then
            echo "$file:$n: include \"$inc\": unknown folder '$idir'"
            echo x
        elif [ "$ir" -gt "$r" ]; then
            echo "$file:$n: '$dir' may not include '$idir' (it lies above; see docs/ARCHITECTURE.md)"
            echo x
        fi
    done | grep -v '^x$' && bad=1
done
if [ $bad -ne 0 ]; then
    echo "include rules: FAILED"
    exit 1
fi
echo "include rules: ok ($(ls "$src"/*/*.[ch] | wc -l) files)"
