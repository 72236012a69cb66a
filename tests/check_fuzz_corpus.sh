#!/usr/bin/env bash
# Replays every fuzz target over its committed corpus (tests/fuzz/corpus/<target>/) and, when the ICT
# data is there, over samples cut small from it at run time (the data itself is never committed):
#   obj:     the first lines of the neutral, a file cut mid-line, and a piece with the faces on its
#            first 300 vertices (the api target runs its pipeline on that piece too);
#   markers: the first pairs of remeshed_c's marker file, and the file cut mid-line;
#   edges:   pairs made from the neutral's face corners (modulo the fuzz mesh's 31 vertices), with
#            and without a matching "# vertices" header.
set -euo pipefail
src=$1 build=$2
cuts=$build/fuzz/ict_cuts
rm -rf "$cuts"
mkdir -p "$cuts/obj" "$cuts/api" "$cuts/markers" "$cuts/edges"
if [ -n "${VEBS_ICT_DIR:-}" ] && [ -f "$VEBS_ICT_DIR/FaceXModel/generic_neutral_mesh.obj" ]; then
  neutral=$VEBS_ICT_DIR/FaceXModel/generic_neutral_mesh.obj
  head -c 30000 "$neutral" > "$cuts/obj/cut_mid_line.obj"
  grep -m 400 '^v ' "$neutral" > "$cuts/obj/vertices_only.obj"
  { grep -m 300 '^v ' "$neutral"; grep '^f ' "$neutral" | awk '{ok=1; for (i=2;i<=NF;i++) { split($i,a,"/"); if (a[1]+0>300) ok=0 } if (ok) print }'; } > "$cuts/obj/small_piece.obj"
  cp "$cuts/obj/small_piece.obj" "$cuts/api/small_piece.obj"
  markers=$VEBS_ICT_DIR/targets/remeshed_c.markers.txt
  if [ -f "$markers" ]; then
    head -n 40 "$markers" > "$cuts/markers/first_pairs.txt"
    head -c 300 "$markers" > "$cuts/markers/cut_mid_line.txt"
  fi
  # The edges target reads its first byte as the mesh size: 0x1d is 31 vertices.
  { printf '\x1d'; grep -m 200 '^f ' "$neutral" | awk '{split($2,a,"/"); split($3,b,"/"); x=(a[1]-1)%31; y=(b[1]-1)%31; if (x!=y && x!=30 && y!=30) print x, y}' | sort -u -k1,1n -k2,2n | awk '!seen[($1<$2)?$1" "$2:$2" "$1]++'; } > "$cuts/edges/face_pairs.txt"
  { printf '\x1d# vertices 31\n'; tail -c +2 "$cuts/edges/face_pairs.txt"; } > "$cuts/edges/face_pairs_header.txt"
fi
for replay in "$build"/fuzz/replay_*; do
  name=${replay##*/replay_}
  dirs=("$src/tests/fuzz/corpus/$name")
  [ -d "$cuts/$name" ] && [ -n "$(ls -A "$cuts/$name")" ] && dirs+=("$cuts/$name")
  out=$("$replay" "${dirs[@]}") # a failing replay fails the check (inside echo's $(...) it would not)
  echo "== $name: $out"
done
