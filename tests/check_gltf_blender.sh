#!/usr/bin/env bash
# Blender (Debian's `blender` package, headless, its own glTF importer) imports the GLB that
# `vebs transfer --glb --lines` writes (jawOpen and mouthPucker onto thin_cheek_a) and finds one face
# object with one UV layer, the shape keys named as the template's, the virtual edges as an object of
# their own, and the basis and every key within 1e-6 m of the target and result OBJs in metres
# (tests/gltf/blender_check.py). Skipped (77) without Blender or the ICT data, except in CI (CI=true),
# where a missing Blender fails.
set -euo pipefail
src=$1 build=$2
. "$src/tests/gltf/client_fixture.sh"
client_required blender "apt-get install blender" command -v blender
work=$build/check_gltf_blender
transfer_glb "$work"
# The OBJ results carry 9 significant digits (float round trip); the GLB is float: both within 1e-6 m.
blender -b --factory-startup --python-exit-code 1 --python "$src/tests/gltf/blender_check.py" -- \
  "$work/transfer.glb" "$target" "$work/out" 0.01 jawOpen mouthPucker > "$work/blender.log" 2>&1 ||
  { cat "$work/blender.log"; exit 1; }
grep -E '^(basis|jawOpen|mouthPucker|virtual edges|Blender)' "$work/blender.log"
