#!/usr/bin/env bash
# assimp (Debian's libassimp, what engine importers use) reads the GLB that `vebs transfer --glb --lines`
# writes (jawOpen and mouthPucker onto thin_cheek_a): the face mesh with the seam-split vertex count and
# one anim mesh (morph target) per template shape, named as the template's, its basis and anim meshes
# within 1e-6 m of the target and result OBJs in metres, and the virtual-edge mesh with the same morph
# targets (tests/gltf/assimp_dump.c, assimp_compare.py). Also `assimp info` (assimp-utils) on the file.
# Skipped (77) without libassimp-dev or the ICT data, except in CI (CI=true), where a missing assimp fails.
set -euo pipefail
src=$1 build=$2
. "$src/tests/gltf/client_fixture.sh"
client_required "libassimp-dev and assimp-utils" "apt-get install libassimp-dev assimp-utils" \
  bash -c 'test -f /usr/include/assimp/cimport.h && command -v assimp'
work=$build/check_gltf_assimp
transfer_glb "$work"
cc -O1 -o "$work/assimp_dump" "$src/tests/gltf/assimp_dump.c" -lassimp
assimp info "$work/transfer.glb" > "$work/info.log" 2>&1 || { cat "$work/info.log"; exit 1; }
grep -q '^Meshes: *2$' "$work/info.log" || { echo "assimp info: not 2 meshes"; cat "$work/info.log"; exit 1; }
"$work/assimp_dump" "$work/transfer.glb" > "$work/dump.txt"
python3 "$src/tests/gltf/assimp_compare.py" "$target" "$work/out" 0.01 jawOpen mouthPucker < "$work/dump.txt"
