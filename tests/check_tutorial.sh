#!/usr/bin/env bash
# docs/tutorial.md shows examples/tutorial/transfer.c and examples/python/generate.py exactly (each
# code block follows a "<!-- file: PATH -->" line); both run on the ICT head onto thin_cheek_a, and the
# OBJs they write are the same bytes.
set -euo pipefail
src=$1 build=$2
export OPENBLAS_NUM_THREADS=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
blocks=0
for file in $(sed -n 's/^<!-- file: \(.*\) -->$/\1/p' "$src/docs/tutorial.md"); do
  awk -v f="$file" '$0 == "<!-- file: " f " -->" { on = 1; next }
                    on && /^```/ { if (inside) exit; inside = 1; next }
                    inside { print }' "$src/docs/tutorial.md" > "$tmp/block"
  diff -u "$src/$file" "$tmp/block" || { echo "docs/tutorial.md's copy of $file differs from the file"; exit 1; }
  blocks=$((blocks + 1))
done
[ $blocks -eq 2 ] || { echo "docs/tutorial.md shows $blocks example files, expected 2"; exit 1; }
if [ -z "${VEBS_ICT_DIR:-}" ]; then
  echo "docs/tutorial.md's code equals the example files; SKIPPED: running them needs the ICT-FaceKit data" \
       "(configure with -DVEBS_DATA_DIR=DIR, DIR holding ict-facekit/)"
  exit 77
fi
face=$VEBS_ICT_DIR/FaceXModel target=$VEBS_ICT_DIR/targets/thin_cheek_a.obj
mkdir -p "$tmp/c" "$tmp/py"
shapes=(jawOpen mouthPucker mouthLeft eyeBlink_L browInnerUp_R cheekPuff_L)
"$build/examples/transfer" "$face/generic_neutral_mesh.obj" "$target" "$tmp/c" \
  $(for s in "${shapes[@]}"; do echo "$face/$s.obj"; done)
PYTHONPATH="$src/python" /usr/bin/python3 "$src/examples/python/generate.py" "$VEBS_ICT_DIR" "$target" "$tmp/py"
[ "$(ls "$tmp/py" | wc -l)" -eq 57 ] || { echo "generate.py wrote $(ls "$tmp/py" | wc -l) shapes, expected 57"; exit 1; }
for s in "${shapes[@]}"; do
  cmp "$tmp/c/$s.obj" "$tmp/py/$s.obj" || { echo "the C and Python tutorials differ on $s"; exit 1; }
done
echo "tutorial code equals the example files; C and Python agree byte for byte on ${#shapes[@]} ICT shapes"
