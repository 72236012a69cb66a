#!/usr/bin/env bash
# glTF in, glTF out, with real clients (issue 15): Blender exports a template (the ICT neutral with
# three shape keys) and a character (thin_cheek_a with a UV map and a material, and a second object)
# as GLB (tests/gltf/blender_export.py); `vebs transfer --template T.glb --target C.glb --glb OUT.glb`
# runs on those; Blender imports OUT.glb and finds all of the character and the new shape keys within
# 1e-6 m of the library's results, computed apart: the welded head written as OBJ (Python, vebs.GltfFile)
# and `vebs transfer --template T.glb --target head.obj --unit m --out DIR` (tests/gltf/blender_import_check.py).
# Mixed inputs (an OBJ template in cm onto a glTF character; a glTF template onto an OBJ in m) agree
# within 1e-6 m. The
# glTF-Validator then finds no error or warning in OUT.glb that C.glb does not have. Skipped (77)
# without Blender or the ICT data, except in CI (CI=true); without node the validator part is skipped.
set -euo pipefail
src=$1 build=$2
. "$src/tests/gltf/client_fixture.sh"
client_required blender "apt-get install blender" command -v blender
work=$build/check_gltf_import
rm -rf "$work"; mkdir -p "$work"
cli=${VEBS_CLI:-$build/vebs} ict=$VEBS_ICT_DIR/FaceXModel
shapes=(jawOpen mouthSmile_L eyeBlink_L)
paths=()
for s in "${shapes[@]}"; do paths+=("$ict/$s.obj"); done
blender -b --factory-startup --python-exit-code 1 --python "$src/tests/gltf/blender_export.py" -- \
  "$work/T.glb" "$work/C.glb" "$ict/generic_neutral_mesh.obj" "$VEBS_ICT_DIR/targets/thin_cheek_a.obj" \
  "${paths[@]}" > "$work/export.log" 2>&1 || { cat "$work/export.log"; exit 1; }
grep '^Blender' "$work/export.log"
"$cli" transfer --template "$work/T.glb" --target "$work/C.glb" --target-mesh Head --glb "$work/OUT.glb" \
  --report "$work/report.json" > "$work/transfer.log" 2>&1 || { cat "$work/transfer.log"; exit 1; }
python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert r['inputs']['template'].endswith('T.glb') and \
[s['name'] for s in r['shapes']] == ['jawOpen.obj', 'mouthSmile_L.obj', 'eyeBlink_L.obj'], r['inputs']" "$work/report.json"
# The reference: the welded head as OBJ (and its weld map), then the OBJ path of the same transfer.
PYTHONPATH=$src/python /usr/bin/python3 - "$work" << 'PY'
import sys
import numpy as np
import vebs
work = sys.argv[1]
with vebs.GltfFile(work + "/C.glb") as f:
    head = f.find_mesh("Head")
    f.mesh(head).save_obj(work + "/head.obj")
    np.savetxt(work + "/weld.txt", f.weld_map(head), fmt="%d")
PY
"$cli" transfer --template "$work/T.glb" --target "$work/head.obj" --unit m --out "$work/ref" > "$work/ref.log" 2>&1 ||
  { cat "$work/ref.log"; exit 1; }
blender -b --factory-startup --python-exit-code 1 --python "$src/tests/gltf/blender_import_check.py" -- \
  "$work/C.glb" "$work/OUT.glb" "$work/weld.txt" "$work/ref" "${shapes[@]}" > "$work/import.log" 2>&1 ||
  { cat "$work/import.log"; exit 1; }
grep -E '^(Head|Cube|Hat|jawOpen|mouthSmile_L|eyeBlink_L|Blender|FAIL)' "$work/import.log"
# Mixed inputs, both ways, on files that keep the OBJ's vertex order (written by vebs's exporter, whose
# seam copies follow their vertex, so the weld numbers the vertices as the OBJ does; Blender's export
# orders them its own way, which needs a correspondence): the OBJ template (centimetres) onto a glTF
# character (metres), against a glTF template (the same neutral and shapes in metres) onto the
# character as an OBJ in metres (--unit m). The CLI scales the template into the target's unit; the
# two agree within 1e-6 m (the glTF template is float).
mkdir -p "$work/source"
ln -sf "${paths[@]}" "$work/source/"
PYTHONPATH=$src/python /usr/bin/python3 - "$work" "$VEBS_ICT_DIR/targets/thin_cheek_a.obj" \
  "$ict/generic_neutral_mesh.obj" "${paths[@]}" << 'PY'
import os, sys
import vebs
work, obj, neutral, shapes = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
with vebs.Gltf(vebs.Mesh.load_obj(obj), name="thin_cheek_a", normals=True, unit_scale=0.01) as g:
    g.set_texcoords_obj(obj)
    g.write(work + "/C_vebs.glb")
with vebs.GltfFile(work + "/C_vebs.glb") as f:
    f.mesh(0).save_obj(work + "/C_vebs.obj")
with vebs.Gltf(vebs.Mesh.load_obj(neutral), name="ict", unit_scale=0.01) as g:
    for path in shapes:
        g.add_morph(os.path.basename(path)[:-4], vebs.Mesh.load_obj(path).positions)
    g.write(work + "/T_vebs.glb")
PY
"$cli" transfer --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$work/source" --target "$work/C_vebs.glb" \
  --glb "$work/OUT_mixed.glb" > "$work/mixed.log" 2>&1 || { cat "$work/mixed.log"; exit 1; }
"$cli" transfer --template "$work/T_vebs.glb" --target "$work/C_vebs.obj" --unit m --out "$work/ref_mixed" \
  > "$work/ref_mixed.log" 2>&1 || { cat "$work/ref_mixed.log"; exit 1; }
PYTHONPATH=$src/python /usr/bin/python3 - "$work" "${shapes[@]}" << 'PY'
import sys
import numpy as np
import vebs
work, names = sys.argv[1], sys.argv[2:]
with vebs.GltfFile(work + "/OUT_mixed.glb") as f:
    got = f.morph_names(0)
    assert sorted(got) == sorted(names), got
    for k, name in enumerate(got):
        d = np.abs(f.morph(0, k) - vebs.Mesh.load_obj(work + "/ref_mixed/" + name + ".obj").positions).max()
        print(f"OBJ template (cm) onto a glTF character (m), {name}: {d:.3g} m from glTF template onto OBJ (m)")
        assert d <= 1e-6, name
PY
if command -v node > /dev/null && command -v npm > /dev/null; then
  bash "$src/tests/gltf/setup.sh" "$src" "$build"
  node "$build/gltf-node/validate_compare.mjs" "$work/C.glb" "$work/OUT.glb"
elif [ -n "${CI:-}" ]; then
  echo "node and npm are required in CI (.ci/setup installs nodejs and npm)"; exit 1
else
  echo "glTF-Validator part skipped: node or npm is not installed"
fi
