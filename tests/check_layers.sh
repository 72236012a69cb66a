#!/usr/bin/env bash
# The layers of lib/: a folder includes only headers of its own folder or of folders below it, and
# writes every internal include with its folder ("geometry/bvh.h", lib/ being the include root).
# The order below is the one statement of the layers: docs/architecture.md and the folder list in
# CMakeLists.txt must say the same, and every folder of lib/ must be in it.
set -euo pipefail
src=$1

layers="base geometry numeric vedges corr transfer retarget rig measure io demo"

fail=0
rank_of() {
    local i=0 l
    for l in $layers; do
        [ "$l" = "$1" ] && { echo $i; return; }
        i=$((i + 1))
    done
    echo -1
}

for dir in "$src"/lib/*/; do
    folder=$(basename "$dir")
    if [ "$(rank_of "$folder")" -lt 0 ]; then
        echo "lib/$folder/: a folder that is not in the layer order of tests/check_layers.sh"
        fail=1
    fi
done
for f in "$src"/lib/*.c "$src"/lib/*.h; do
    [ -e "$f" ] && { echo "${f#"$src"/}: a source outside the layer folders"; fail=1; }
done

for f in "$src"/lib/*/*.c "$src"/lib/*/*.h; do
    rel=${f#"$src"/}
    folder=$(basename "$(dirname "$f")")
    own=$(rank_of "$folder")
    while IFS=: read -r line header; do
        case $header in
        vebs/*) continue ;; # the public header
        */*) ;;
        *)
            echo "$rel:$line: #include \"$header\" names no folder (write \"<folder>/$header\")"
            fail=1
            continue
            ;;
        esac
        target=${header%%/*}
        rank=$(rank_of "$target")
        if [ "$rank" -lt 0 ]; then
            echo "$rel:$line: #include \"$header\": $target/ is not a layer"
            fail=1
        elif [ "$rank" -gt "$own" ]; then
            echo "$rel:$line: #include \"$header\": $folder/ is below $target/ and may not use it"
            fail=1
        elif [ ! -e "$src/lib/$header" ]; then
            echo "$rel:$line: #include \"$header\": no such file in lib/"
            fail=1
        fi
    done < <(grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$f" |
        sed 's/^\([0-9]*\):[^"]*"\([^"]*\)".*/\1:\2/')
done

# The same order in the two other places that state it.
arrow=$(echo "$layers" | sed 's/ / < /g')
if ! grep -qF "Layers, lowest first: $arrow" "$src/docs/architecture.md"; then
    echo "docs/architecture.md: no line \"Layers, lowest first: $arrow\""
    fail=1
fi
if ! grep -qF "set(VEBS_LIB_FOLDERS $layers)" "$src/CMakeLists.txt"; then
    echo "CMakeLists.txt: no line \"set(VEBS_LIB_FOLDERS $layers)\""
    fail=1
fi

[ $fail -eq 0 ] || exit 1
echo "lib/: every include goes to its own layer or one below ($arrow)"
