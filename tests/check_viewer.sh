#!/usr/bin/env bash
# The viewer as a person meets it: `vebs view` serves the page (docs/viewer, with three.js staged from
# npm by tests/gltf/setup.sh) and a GLB that test_gltf writes (the ICT head with five template shapes,
# normals and its virtual edges, with a report fixture; a sheet with lines and a weight animation) on
# the loopback address; Debian's headless Chromium, driven by npm playwright-core, opens each, and
# tests/gltf/viewer_check.mjs checks that every blendshape is listed, the virtual edges are drawn,
# moving a slider changes the picture and paints the report's triangles red, and the animation plays.
# The screenshots stay in BUILD/check_viewer/ as test artifacts.
set -euo pipefail
src=$1 build=$2
if ! command -v node > /dev/null || ! command -v npm > /dev/null || [ ! -x /usr/bin/chromium ]; then
  if [ -n "${CI:-}" ]; then
    echo "node, npm and /usr/bin/chromium are required in CI (.ci/setup installs nodejs, npm and chromium)"; exit 1
  fi
  echo "SKIPPED: the viewer check needs node, npm and Debian's chromium (/usr/bin/chromium), missing here"
  exit 77
fi
work=$build/check_viewer
rm -rf "$work"; mkdir -p "$work"
bash "$src/tests/gltf/setup.sh" "$src" "$build"
VEBS_TEST_TMP=$work "$build/tests/test_gltf" > "$work/test_gltf.log" 2>&1 || { cat "$work/test_gltf.log"; exit 1; }
cli=${VEBS_CLI:-$build/vebs}
server=
trap '[ -z "$server" ] || { kill "$server" 2> /dev/null || true; wait "$server" 2> /dev/null || true; }' EXIT

# view STEM [REPORT]: serves STEM.glb (with the report) through `vebs view --port 0`, runs the browser
# check on it, and stops the server.
view() {
  local stem=$1 url=
  local args=("$work/$stem.glb")
  [ -z "${2:-}" ] || args+=(--report "$2")
  "$cli" view "${args[@]}" --port 0 > "$work/$stem.server.log" 2>&1 &
  server=$!
  for _ in $(seq 100); do
    url=$(sed -n 's/^  open \(http:[^ ]*\).*/\1/p' "$work/$stem.server.log")
    [ -n "$url" ] && break
    kill -0 "$server" 2> /dev/null || break
    sleep 0.1
  done
  [ -n "$url" ] || { echo "vebs view did not start:"; cat "$work/$stem.server.log"; exit 1; }
  echo "$(head -1 "$work/$stem.server.log") at $url"
  node "$build/gltf-node/viewer_check.mjs" "$url" "$work/$stem.expect.json" "$work" "viewer_${stem#gltf_}"
  kill "$server"; wait "$server" 2> /dev/null || true
  server=
}

# The ICT head with its virtual edges and a report (when the data is configured), and the sheet with
# lines and a weight animation.
[ ! -f "$work/gltf_ict.glb" ] || view gltf_ict "$work/gltf_ict.report.json"
view gltf_sheet
echo "viewer: screenshots kept in $work: $(cd "$work" && ls viewer_*.png | tr '\n' ' ')"
