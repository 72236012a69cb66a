#!/usr/bin/env bash
# Real glTF clients read libvebs's GLB files: the Khronos glTF-Validator (npm gltf-validator) must
# report 0 errors and 0 warnings on each, and three.js's GLTFLoader (npm three, in node) must load each
# with every morph target name and the right vertex count, line primitive and animation. The files are
# written by test_gltf into a folder of this check (a small grid with escaped names, a sheet with
# normals, lines and an animation, and the ICT head with five template shapes), plus the GLBs the CLI
# writes: `vebs transfer --glb` (with the virtual edges) and `vebs retarget --glb` (with a weight
# animation).
set -euo pipefail
src=$1 build=$2
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
  if [ -n "${CI:-}" ]; then
    echo "node and npm are required in CI (.ci/setup installs nodejs and npm)"; exit 1
  fi
  echo "SKIPPED: node or npm is not installed here, so the glTF clients cannot run (install nodejs and npm)"
  exit 77
fi
work=$build/check_gltf_clients
rm -rf "$work"; mkdir -p "$work"
bash "$src/tests/gltf/setup.sh" "$src" "$build"
VEBS_TEST_TMP=$work "$build/tests/test_gltf" > "$work/test_gltf.log" 2>&1 || { cat "$work/test_gltf.log"; exit 1; }
[ -n "${VEBS_DATA_DIR:-}" ] && [ ! -f "$work/gltf_ict.glb" ] && { echo "test_gltf wrote no ICT file"; exit 1; }
cli=${VEBS_CLI:-$build/vebs}
ict=${VEBS_ICT_DIR:-}/FaceXModel

# expect STEM VERTICES LINES FRAMES NAME...: what a client must find in STEM.glb.
expect() {
  local stem=$1 vertices=$2 lines=$3 frames=$4; shift 4
  printf '{"vertexCount": %s, "lineCount": %s, "frameCount": %s, "targetNames": [%s]}\n' "$vertices" "$lines" \
    "$frames" "$(printf '"%s",' "$@" | sed 's/,$//')" > "$work/$stem.expect.json"
}

# `vebs retarget --glb`: three ICT shapes as both template and target set, a performance of three frames.
if [ -n "${VEBS_DATA_DIR:-}" ] && "$cli" retarget --help > /dev/null 2>&1; then
  r=$work/retarget
  mkdir -p "$r/source" "$r/target" "$r/frames"
  shapes=(eyeBlink_L jawOpen mouthSmile_L) # file-name order, the order the CLI adds them
  for s in "${shapes[@]}"; do
    ln -s "$ict/$s.obj" "$r/source/$s.obj"
    ln -s "$ict/$s.obj" "$r/target/$s.obj"
  done
  ln -s "$ict/generic_neutral_mesh.obj" "$r/target/neutral.obj"
  ln -s "$ict/jawOpen.obj" "$r/frames/f0.obj"
  ln -s "$ict/generic_neutral_mesh.obj" "$r/frames/f1.obj"
  ln -s "$ict/mouthSmile_L.obj" "$r/frames/f2.obj"
  "$cli" retarget --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$r/source" --target-dir "$r/target" \
    --frames "$r/frames" --out "$r/out" --glb "$work/cli_retarget.glb" > "$r/log" 2>&1 || { cat "$r/log"; exit 1; }
  expect cli_retarget 28911 0 3 "${shapes[@]}" # the 28,911 vt of the neutral OBJ split its vertices
fi
# `vebs transfer --glb --lines`: two ICT shapes onto the thin-cheeked target, with its virtual edges as a
# node of lines; its 28,911 vt split the 26,719 vertices into 28,911 (TEXCOORD_0). And the same sparse
# (--sparse 1e-7) and without normals (--no-normals), and sparse and quantized (--sparse 0 --quantize), which three.js reads within the quantization step of
# the float file.
if [ -n "${VEBS_DATA_DIR:-}" ] && "$cli" transfer --help 2> /dev/null | grep -- --glb > /dev/null; then # grep -q would end the pipe early (pipefail: SIGPIPE)
  t=$work/transfer
  mkdir -p "$t/source"
  ln -s "$ict/jawOpen.obj" "$ict/mouthPucker.obj" "$t/source/"
  "$cli" transfer --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$t/source" \
    --target "$VEBS_ICT_DIR/targets/thin_cheek_a.obj" --out "$t/out" --glb "$work/cli_transfer.glb" --lines > "$t/log" 2>&1 ||
    { cat "$t/log"; exit 1; }
  used=$(sed -n 's/^virtual edges .* \([0-9]*\) used.*/\1/p' "$t/log")
  expect cli_transfer 28911 "$used" 0 jawOpen mouthPucker
  "$cli" transfer --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$t/source" \
    --target "$VEBS_ICT_DIR/targets/thin_cheek_a.obj" --out "$t/out" --glb "$work/cli_transfer_sparse.glb" \
    --sparse 1e-7 --no-normals > "$t/log" 2>&1 || { cat "$t/log"; exit 1; }
  expect cli_transfer_sparse 28911 0 0 jawOpen mouthPucker
  "$cli" transfer --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$t/source" \
    --target "$VEBS_ICT_DIR/targets/thin_cheek_a.obj" --out "$t/out" --glb "$work/cli_transfer_quantized.glb" \
    --sparse 0 --quantize > "$t/log" 2>&1 || { cat "$t/log"; exit 1; }
  expect cli_transfer_quantized 28911 0 0 jawOpen mouthPucker
  # three.js reads it within the quantization step of the float file: half of S / 32767 for the deltas
  # (S = the node scale), plus float rounding of the base divided by S and multiplied back.
  step=$(python3 -c "import json,struct,sys; d=open(sys.argv[1],'rb').read(); n=struct.unpack('<I',d[12:16])[0]; \
print(json.loads(d[20:20+n])['nodes'][0]['scale'][0] / 32767 / 2 * 1.001 + 1e-7)" "$work/cli_transfer_quantized.glb")
  sed -i "s|}\$|, \"sameAs\": \"cli_transfer.glb\", \"within\": $step}|" "$work/cli_transfer_quantized.expect.json"
fi
files=("$work"/*.glb)
node --version
node "$build/gltf-node/validate.mjs" "${files[@]}"
node "$build/gltf-node/load_three.mjs" "${files[@]}"
echo "glTF clients: ${#files[@]} files valid and loaded"
