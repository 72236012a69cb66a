#!/usr/bin/env bash
# Blender (Debian's `blender` package, headless, its own glTF importer) imports the GLB that
# `vebs transfer --glb --lines` writes (jawOpen and mouthPucker onto thin_cheek_a) and finds one face
# object with one UV layer, the shape keys named as the template's, the virtual edges as an object of
# their own, and the basis and every key within 1e-6 m of the target and result OBJs in metres
# (tests/gltf/blender_check.py). Skipped (77) without Blender or the ICT data, except in CI (CI=true),
# where a missing Blender fails.
set -euo pipefail
src=$1 build=$2
if ! command -v blender > /dev/null; then
  [ -n "${CI:-}" ] && { echo "blender is required in CI (.ci/setup installs it)"; exit 1; }
  echo "SKIPPED: blender is not installed (apt-get install blender)"; exit 77
fi
[ -n "${VEBS_ICT_DIR:-}" ] || { echo "SKIPPED: no ICT data (configure with VEBS_DATA_DIR)"; exit 77; }
cli=${VEBS_CLI:-$build/vebs}
ict=$VEBS_ICT_DIR/FaceXModel
work=$build/check_gltf_blender
rm -rf "$work"; mkdir -p "$work/source"
ln -s "$ict/jawOpen.obj" "$ict/mouthPucker.obj" "$work/source/"
target=$VEBS_ICT_DIR/targets/thin_cheek_a.obj
"$cli" transfer --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$work/source" --target "$target" \
  --out "$work/out" --glb "$work/transfer.glb" --lines > "$work/transfer.log" 2>&1 || { cat "$work/transfer.log"; exit 1; }
# The OBJ results carry 9 significant digits (float round trip); the GLB is float: both within 1e-6 m.
blender -b --factory-startup --python-exit-code 1 --python "$src/tests/gltf/blender_check.py" -- \
  "$work/transfer.glb" "$target" "$work/out" 0.01 jawOpen mouthPucker > "$work/blender.log" 2>&1 ||
  { cat "$work/blender.log"; exit 1; }
grep -E '^(basis|jawOpen|mouthPucker|virtual edges|Blender)' "$work/blender.log"
