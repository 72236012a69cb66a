#!/usr/bin/env bash
# vebs transfer's glTF inputs from the command line, without the ICT data (the grid GLBs of the glTF
# fuzz corpus): every misuse of --template, --template-mesh, --target-mesh, --out and the export
# options is a usage error (exit 2) whose message names the flag, a result name that the character
# already has is refused before the solve, and a glTF template with a glTF character writes a GLB
# that holds the character's targets and the new ones (named by the template's), with no glTF-Validator
# error or warning that the character lacks (its weight animation extended).
set -euo pipefail
src=$1 build=$2
cli=${VEBS_CLI:-$build/vebs}
work=$build/check_gltf_cli
rm -rf "$work"; mkdir -p "$work"
grid=$src/tests/fuzz/corpus/gltf/seam.glb          # a grid mesh "grid" with targets up and side
quantized=$src/tests/fuzz/corpus/gltf/quantized_sparse.glb
fail() { echo "FAIL: $*"; exit 1; }
# usage ARGS... -- TEXT: vebs transfer ARGS exits 2 and its message contains TEXT.
usage() {
  local args=() text
  while [ "$1" != "--" ]; do args+=("$1"); shift; done
  text=$2
  local status=0
  "$cli" transfer "${args[@]}" > "$work/out" 2> "$work/err" || status=$?
  [ $status -eq 2 ] || fail "vebs transfer ${args[*]} exits $status, expected 2: $(cat "$work/err")"
  grep -qF -- "$text" "$work/err" || fail "vebs transfer ${args[*]}: '$(cat "$work/err")' does not say '$text'"
  echo "usage error: ${args[*]##*/}: $(cat "$work/err")"
}
usage --template "$grid" --source-rest a.obj --target "$grid" --glb "$work/o.glb" -- "--template replaces --source-rest"
usage --template "$work/t.obj" --target "$grid" --glb "$work/o.glb" -- "--template needs a glTF file"
usage --source-rest a.obj --source-dir . --template-mesh x --target b.obj --out "$work/o" -- "--template-mesh names a mesh"
usage --source-rest a.obj --source-dir . --target b.obj --target-mesh x --out "$work/o" -- "--target-mesh names a mesh of a glTF target"
usage --template "$grid" --target "$grid" --out "$work/o" -- "--out writes OBJ files like the target's OBJ"
usage --template "$grid" --target "$grid" -- "give --out DIR (OBJ results) or --glb OUT.glb"
usage --template "$grid" --target "$grid" --glb "$work/o.glb" --quantize -- "--sparse, --quantize and --lines"
usage --template "$grid" --target "$grid" --template-mesh nose --glb "$work/o.glb" -- "has no mesh named 'nose'"
# The same names as the character's own targets: refused before any solve.
usage --template "$grid" --target "$quantized" --glb "$work/o.glb" -- "already has a morph target named 'up'"
[ ! -e "$work/o.glb" ] || fail "a refused run wrote o.glb"
# A glTF template onto a glTF character with targets of other names: the character's targets kept, the
# template's added after them. The character: the grid with its targets renamed (JSON edited here).
python3 - "$grid" "$work/character.glb" << 'PY'
import json, struct, sys
data = open(sys.argv[1], "rb").read()
n = struct.unpack_from("<I", data, 12)[0]
doc = json.loads(data[20:20 + n])
doc["meshes"][0]["extras"]["targetNames"] = ["smile", "frown"]
text = json.dumps(doc).encode()
text += b" " * (-len(text) % 4)
rest = data[20 + n:]
open(sys.argv[2], "wb").write(struct.pack("<III", 0x46546C67, 2, 20 + len(text) + len(rest)) +
                              struct.pack("<II", len(text), 0x4E4F534A) + text + rest)
PY
"$cli" transfer --template "$grid" --target "$work/character.glb" --glb "$work/out.glb" --ve off > "$work/log" 2>&1 ||
  { cat "$work/log"; fail "the glTF transfer failed"; }
python3 - "$work/out.glb" << 'PY'
import json, struct, sys
data = open(sys.argv[1], "rb").read()
n = struct.unpack_from("<I", data, 12)[0]
doc = json.loads(data[20:20 + n])
names = doc["meshes"][0]["extras"]["targetNames"]
assert names == ["smile", "frown", "up", "side"], names
assert all(len(p["targets"]) == 4 for p in doc["meshes"][0]["primitives"])
print("glTF template onto a glTF character: targets", names)
PY
# The character has a weight animation: its extended sampler output must keep the file valid.
if command -v node > /dev/null && command -v npm > /dev/null; then
  bash "$src/tests/gltf/setup.sh" "$src" "$build"
  node "$build/gltf-node/validate_compare.mjs" "$work/character.glb" "$work/out.glb"
elif [ -n "${CI:-}" ]; then
  fail "node and npm are required in CI (.ci/setup installs nodejs and npm)"
fi
