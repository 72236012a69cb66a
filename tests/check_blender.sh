#!/usr/bin/env bash
# The Blender add-on in headless Blender (docs/blender.md): build/vebs_blender.zip installed through
# Preferences into a scratch user folder and enabled; the demo head's keys against the library's own
# results, refusals and cancellation leaving the target as it was (blender/tests/check_addon.py demo);
# with the ICT data, the 57 expressions onto thin_cheek_a, timed, and a scaled and turned target;
# without libvebs, the message; and the folder cmake --install writes beside the Python package,
# linked into Blender's add-on folder, loading the installed package and library without VEBS_LIBRARY;
# under Xvfb, the interactive path: the worker thread and modal handler, Esc, one undo step.
# Skipped (77) without blender, except in CI (CI=true), where .ci/setup installs it.
set -euo pipefail
src=$1 build=$2
if ! command -v blender > /dev/null; then
  if [ "${CI:-}" = true ]; then echo "check_blender: blender is not installed (.ci/setup installs it)"; exit 1; fi
  echo "check_blender: blender is not installed (apt-get install blender): skipped"; exit 77
fi
cmake --build "$build" --target vebs_blender_zip > /dev/null
zip=$build/vebs_blender.zip
work=$build/check_blender
rm -rf "$work"; mkdir -p "$work"
check=$src/blender/tests/check_addon.py
run() { # run NAME ARGS...: one headless Blender session with its own user folders
  local name=$1; shift
  mkdir -p "$work/$name/scripts" "$work/$name/config"
  if ! env -u PYTHONPATH BLENDER_USER_SCRIPTS="$work/$name/scripts" BLENDER_USER_CONFIG="$work/$name/config" \
       blender -b --factory-startup --python-exit-code 1 --python "$check" -- "$@" > "$work/$name.log" 2>&1; then
    echo "check_blender: $name failed:"; grep -v '^Warning: \|^Info: ' "$work/$name.log" | tail -n 40; exit 1
  fi
  grep '^ok: \|^ICT\|^demo\|^align\|^add-on\|^check_addon' "$work/$name.log"
}
/usr/bin/python3 - "$zip" <<'PY' || exit 1
import sys, zipfile
names = set(zipfile.ZipFile(sys.argv[1]).namelist())
need = {"vebs_blender/__init__.py", "vebs_blender/blender_manifest.toml", "vebs_blender/vebs/_native.py"}
if need - names:
    sys.exit("the zip lacks %s" % ", ".join(sorted(need - names)))
# The 4.2+ manifest and the 3.x/4.x bl_info agree, and the manifest has the fields Blender requires.
import ast, tomllib
z = zipfile.ZipFile(sys.argv[1])
manifest = tomllib.loads(z.read("vebs_blender/blender_manifest.toml").decode())
missing = {"schema_version", "id", "version", "name", "tagline", "maintainer", "type", "blender_version_min",
           "license"} - set(manifest)
tree = ast.parse(z.read("vebs_blender/__init__.py").decode())
bl_info = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
               and getattr(n.targets[0], "id", "") == "bl_info")
if missing or manifest["id"] != "vebs_blender" or manifest["type"] != "add-on" \
        or manifest["version"] != ".".join(map(str, bl_info["version"])) or manifest["name"] != bl_info["name"]:
    sys.exit("blender_manifest.toml: missing %s, or it disagrees with bl_info %s" % (sorted(missing), bl_info))
print("zip: the add-on, its vebs copy, a manifest that agrees with bl_info (version %s)" % manifest["version"])
PY
run demo "$zip" demo
if [ -n "${VEBS_ICT_DIR:-}" ]; then
  run ict "$zip" ict "$VEBS_ICT_DIR" "$VEBS_DATA_DIR/ict-facekit/parts.txt"
else
  echo "check_blender: VEBS_ICT_DIR not set (configure with -DVEBS_DATA_DIR): the ICT part is skipped"
fi
python3 -c 'import ctypes.util, sys; sys.exit(ctypes.util.find_library("vebs") is not None)' &&
  VEBS_LIBRARY=$work/no/libvebs.so.1 run nolib "$zip" nolib
# The interactive path (worker thread, modal handler, progress bar, Esc, undo) needs a window: Blender
# under Xvfb, with simulated events (blender/tests/check_modal.py).
if command -v xvfb-run > /dev/null; then
  mkdir -p "$work/modal/scripts" "$work/modal/config"
  if ! env -u PYTHONPATH BLENDER_USER_SCRIPTS="$work/modal/scripts" BLENDER_USER_CONFIG="$work/modal/config" \
       timeout 600 xvfb-run -a -s "-screen 0 1280x800x24" blender --factory-startup --enable-event-simulate \
       --python "$src/blender/tests/check_modal.py" -- "$zip" > "$work/modal.log" 2>&1; then
    echo "check_blender: modal failed:"; grep -v '^Warning: \|^Info: ' "$work/modal.log" | tail -n 40; exit 1
  fi
  grep '^ok: \|^check_modal' "$work/modal.log"
elif [ "${CI:-}" = true ]; then
  echo "check_blender: xvfb-run is not installed (.ci/setup installs xvfb)"; exit 1
else
  echo "check_blender: xvfb-run not installed (apt-get install xvfb): the interactive part is skipped"
fi
# The installed add-on: the python and runtime components into a prefix, the folder linked into the add-ons.
for c in runtime python; do cmake --install "$build" --component $c --prefix "$work/prefix" > /dev/null; done
addon=$work/prefix/lib/python3/dist-packages/vebs_blender
[ -f "$addon/__init__.py" ] && [ -f "$addon/blender_manifest.toml" ] ||
  { echo "cmake --install did not install the add-on"; exit 1; }
mkdir -p "$work/installed/scripts/addons"
ln -s "$addon" "$work/installed/scripts/addons/vebs_blender"
env -u VEBS_LIBRARY bash -c "$(declare -f run); work='$work' check='$check' run installed - installed '$work/prefix'"
echo "check_blender: all passed"
