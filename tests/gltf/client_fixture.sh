# Sourced by the checks that run a real glTF client on a GLB of `vebs transfer` (check_gltf_blender.sh,
# check_gltf_assimp.sh). client_required WHAT HINT TEST...: skip (77) when the command TEST fails, except
# in CI (CI=true), where it fails. transfer_glb WORK: writes WORK/transfer.glb (jawOpen and mouthPucker
# onto thin_cheek_a, with --lines) and the OBJ results in WORK/out; sets $target to the target OBJ.
client_required() {
  local what=$1 hint=$2; shift 2
  if ! "$@" > /dev/null 2>&1; then
    [ -n "${CI:-}" ] && { echo "$what is required in CI (.ci/setup installs it)"; exit 1; }
    echo "SKIPPED: $what is not installed ($hint)"; exit 77
  fi
  [ -n "${VEBS_ICT_DIR:-}" ] || { echo "SKIPPED: no ICT data (configure with VEBS_DATA_DIR)"; exit 77; }
}

transfer_glb() {
  local work=$1 cli=${VEBS_CLI:-$build/vebs} ict=$VEBS_ICT_DIR/FaceXModel
  rm -rf "$work"; mkdir -p "$work/source"
  ln -s "$ict/jawOpen.obj" "$ict/mouthPucker.obj" "$work/source/"
  target=$VEBS_ICT_DIR/targets/thin_cheek_a.obj
  "$cli" transfer --source-rest "$ict/generic_neutral_mesh.obj" --source-dir "$work/source" --target "$target" \
    --out "$work/out" --glb "$work/transfer.glb" --lines > "$work/transfer.log" 2>&1 ||
    { cat "$work/transfer.log"; exit 1; }
}
