#!/usr/bin/env bash
# `vebs transfer` on targets as users have them (issue 14), end to end on the ICT head:
# - an unwritable --out fails before any shape is read: the only source shape is not an OBJ at all,
#   and the error is about --out (exit 1), in well under a second (the time is printed, not asserted);
#   likewise --report, and an unreadable --source, each named by its flag;
# - --source-dir on the ICT folder takes the 57 expressions and leaves the 20 identity components
#   out unless --include asks for them; a pattern matching nothing is a usage error (exit 2);
# - a target in millimetres, turned 90 degrees and moved, is aligned: the summary gives its scale
#   (about 10) and the warning names the unit mismatch; its lip opening is the cm target's x scale;
# - remeshed_c (markers) moved the same way is within 0.005 cm RMS of the unmoved result;
# - a mirrored target fails before solving, naming the axis to flip and --align none, and writes
#   no result; so do a target of another vertex count without markers (naming --markers) and markers
#   on one line (naming --markers, before the fit); a target 1e-6 times the template's size warns and
#   gets 1e-6 times the cm target's lip opening;
# - progress: one line per stage on stderr when it is not a terminal, none with --quiet; the
#   summary's stage times add up to the wall time within 5%.
set -euo pipefail
src=$1 build=$2
cli=${VEBS_CLI:-$build/vebs}
ict=${VEBS_ICT_DIR:-$build/ict}
[ -f "$ict/targets/thin_cheek_a.obj" ] || { echo "SKIPPED: no ICT data"; exit 77; }
work=$build/check_transfer_targets
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
rest=$ict/FaceXModel/generic_neutral_mesh.obj target=$ict/targets/thin_cheek_a.obj
echo "not an obj file" > "$work/garbage.obj"
echo "a file" > "$work/file"

expect() { # expect CODE PATTERN COMMAND...
  local code=$1 pattern=$2; shift 2
  set +e; "$@" > "$work/out" 2> "$work/err"; local got=$?; set -e
  [ "$got" = "$code" ] || { cat "$work/err"; fail "exit $got, not $code: $*"; }
  grep -q -- "$pattern" "$work/err" "$work/out" || { cat "$work/err"; fail "no '$pattern' from: $*"; }
}

start=$(date +%s.%N)
expect 1 "^vebs transfer: --out $work/file/out: cannot be created" \
  "$cli" transfer --source-rest "$rest" --source "$work/garbage.obj" --target "$target" --out "$work/file/out"
end=$(date +%s.%N)
grep -q garbage "$work/err" && fail "the shape was read before --out was checked"
echo "unwritable --out: failed in $(echo "$end - $start" | bc) s"
expect 1 "^vebs transfer: --report $work/file/r.json: cannot be written" \
  "$cli" transfer --source-rest "$rest" --source "$work/garbage.obj" --target "$target" --out "$work/o" \
  --report "$work/file/r.json"
expect 1 "^vebs transfer: --source $work/none.obj: cannot be read" \
  "$cli" transfer --source-rest "$rest" --source "$work/none.obj" --target "$target" --out "$work/o"
[ -e "$work/o" ] && fail "a failed check left $work/o behind"

# Shape choice (--ve off: the choice is what is checked).
start=$(date +%s.%N)
expect 0 "57 shapes" "$cli" transfer --source-rest "$rest" --source-dir "$ict/FaceXModel" --target "$target" \
  --out "$work/all" --ve off
wall=$(echo "$(date +%s.%N) - $start" | bc)
cp "$work/out" "$work/all.out"
grep -q "20 identity components" "$work/out" || fail "the identity components are not reported as left out"
[ -e "$work/all/identity000.obj" ] && fail "identity000 was transferred without being asked for"
# The summary's stage times (load to write) add up to the wall time of the process as the shell sees
# it, within 5%, on these 57 shapes (the process's start and end are outside them).
line=$(grep "^time .*load .* s: .* s of .* s wall" "$work/all.out") ||
  fail "the summary lacks the stage times: $(cat "$work/all.out")"
echo "$line (the process: $wall s)"
echo "$line" | awk -v wall="$wall" '{ for (i = 1; i <= NF; i++) if ($i == "load" || $i == "correspond" ||
      $i == "detect" || $i == "assemble" || $i == "solve" || $i == "write" || $i == "measure") sum += $(i + 1)
      n = split($0, w, " "); stages = w[n - 5]; total = w[n - 2] }
    END { exit !(sum >= 0.999 * stages - 0.002 && sum <= 1.001 * stages + 0.002 && stages >= 0.95 * wall &&
                 stages <= 1.05 * wall && total <= wall) }' ||
  fail "the stage times do not add up to the wall time within 5%"
expect 0 "3 shapes" "$cli" transfer --source-rest "$rest" --source-dir "$ict/FaceXModel" --target "$target" \
  --out "$work/some" --ve off --include 'identity00[01]' --include jawOpen
printf 'jawOpen\n# a comment\nmouthPucker.obj\n' > "$work/shapes.txt"
expect 0 "2 shapes" "$cli" transfer --source-rest "$rest" --source-dir "$ict/FaceXModel" --target "$target" \
  --out "$work/listed" --ve off --shapes "$work/shapes.txt"
expect 2 "--include 'nomatch\*' matches no shape" "$cli" transfer --source-rest "$rest" \
  --source-dir "$ict/FaceXModel" --target "$target" --out "$work/x" --include 'nomatch*'
expect 2 "no source shapes left" "$cli" transfer --source-rest "$rest" --source-dir "$ict/FaceXModel" \
  --target "$target" --out "$work/x" --exclude '*'

# Units and pose: thin_cheek_a in mm, turned 90 degrees about y and moved.
move() { # move IN OUT SCALE [mirror]
  awk -v s="$3" -v m="${4:-0}" '/^v / { x = $2; z = $4; if (m) x = -x;
      printf "v %.12g %.12g %.12g\n", s * z + 100, s * $3 - 50, -s * x + 30; next } { print }' "$1" > "$2"
}
move "$target" "$work/mm.obj" 10
expect 0 "likely a unit mismatch (the target in millimetres, the template in centimetres?)" \
  "$cli" transfer --source-rest "$rest" --source "$ict/FaceXModel/jawOpen.obj" --target "$work/mm.obj" \
  --out "$work/mm" --opening 5533 5517 --report "$work/mm.json"
grep -q "^alignment  *applied (--align auto, clearly away from the identity): estimated scale 9.9" "$work/out" ||
  fail "the summary lacks the alignment: $(cat "$work/out")"
# Progress: stderr is not a terminal here, so one line per stage, in order.
stages=$(sed -n 's/^vebs transfer: \(loading\|detecting\|thinning\|factorizing\|solving\|writing\|measuring\)$/\1/p' "$work/err" |
         tr '\n' ' ')
[ "$stages" = "loading detecting thinning factorizing solving writing measuring " ] ||
  fail "the progress lines are '$stages': $(cat "$work/err")"
# The cm target as shipped is within --align auto's dead zone (solved as given); the same frame as the
# mm target's is --align always.
expect 0 "not applied (--align auto, near the identity)" "$cli" transfer --source-rest "$rest" \
  --source "$ict/FaceXModel/jawOpen.obj" --target "$target" --out "$work/cm" --opening 5533 5517 --quiet
[ -s "$work/err" ] && fail "--quiet wrote to stderr: $(cat "$work/err")"
expect 0 "alignment" "$cli" transfer --source-rest "$rest" --source "$ict/FaceXModel/jawOpen.obj" \
  --target "$target" --out "$work/cm" --opening 5533 5517 --report "$work/cm.json" --align always
mm=$(awk -F': ' '/"opening"/ { gsub(",", "", $2); print $2 }' "$work/mm.json")
cm=$(awk -F': ' '/"opening"/ { gsub(",", "", $2); print $2 }' "$work/cm.json")
echo "jawOpen lip opening: $cm cm on the cm target, $mm mm on the mm target"
awk -v a="$mm" -v b="$cm" 'BEGIN { r = a / (10 * b); exit !(r > 0.999 && r < 1.001) }' ||
  fail "the mm target's opening $mm is not 10 x the cm target's $cm"

# A marker target (another topology) moved the same way: the fit starts from the template moved by the
# markers' similarity, the solve is aligned, and the result maps back onto the unmoved one.
markers=$ict/targets/remeshed_c.markers.txt
move "$ict/targets/remeshed_c.obj" "$work/rc_mm.obj" 10
for t in "$ict/targets/remeshed_c.obj" "$work/rc_mm.obj"; do
  out=$work/rc_$(basename "$t" .obj)
  expect 0 "alignment" "$cli" transfer --source-rest "$rest" --source "$ict/FaceXModel/jawOpen.obj" --target "$t" \
    --markers "$markers" --source-vertices 0-14061 --out "$out"
done
rms=$(awk 'FNR == 1 { file++ } /^v / { if (file == 1) { x[++n] = $2; y[n] = $3; z[n] = $4 } else {
        k++; a = ($2 - 100) / 10; b = ($3 + 50) / 10; c = ($4 - 30) / 10;
        dx = -c - x[k]; dy = b - y[k]; dz = a - z[k]; s += dx * dx + dy * dy + dz * dz } }
      END { printf "%.3g", sqrt(s / k) }' "$work/rc_remeshed_c/jawOpen.obj" "$work/rc_rc_mm/jawOpen.obj")
echo "remeshed_c in mm, turned and moved: jawOpen $rms cm RMS from the unmoved result (goal 0.005)"
awk -v r="$rms" 'BEGIN { exit !(r < 0.005) }' || fail "the moved marker target is $rms cm RMS off"

# A mirror: refused before solving, nothing written.
move "$target" "$work/mirror.obj" 1 1
expect 1 "mirrored" "$cli" transfer --source-rest "$rest" --source "$ict/FaceXModel/jawOpen.obj" \
  --target "$work/mirror.obj" --out "$work/mirror"
grep -q -- "--align none" "$work/err" || fail "the mirror's message does not name --align none"
grep -q "flip the . axis" "$work/err" || fail "the mirror's message does not name an axis"
[ -e "$work/mirror/jawOpen.obj" ] && fail "a refused target wrote a result"
# Bad inputs, each caught before anything is written:
# another vertex count without markers names --markers;
expect 1 "needs --markers FILE" "$cli" transfer --source-rest "$rest" --source "$ict/FaceXModel/jawOpen.obj" \
  --target "$ict/targets/remeshed_c.obj" --out "$work/other"
[ -e "$work/other" ] && fail "a target of another vertex count without markers wrote results"
# markers on one line (three target vertices moved onto a line) name --markers, before the fit;
awk 'BEGIN { p[774] = "0 0 0"; p[779] = "1 1 1"; p[321] = "2 2 2" }
     /^v / { k++; if (k in p) { print "v " p[k]; next } } { print }' "$ict/targets/remeshed_c.obj" > "$work/line.obj"
printf '1225 773\n1888 778\n1052 320\n' > "$work/line.txt"
expect 1 "^vebs transfer: --markers $work/line.txt: the markers give no alignment: .*one line" \
  "$cli" transfer --source-rest "$rest" --source "$ict/FaceXModel/jawOpen.obj" --target "$work/line.obj" \
  --markers "$work/line.txt" --source-vertices 0-14061 --out "$work/line"
[ -e "$work/line" ] && fail "markers on a line wrote results"
# a target 1e-6 times the template's size is solved in its frame, with the warning.
awk '/^v / { printf "v %.12g %.12g %.12g\n", 1e-6 * $2, 1e-6 * $3, 1e-6 * $4; next } { print }' "$target" \
  > "$work/tiny.obj"
expect 0 "warning: the target is 9.96e-07 times the template's size" "$cli" transfer --source-rest "$rest" \
  --source "$ict/FaceXModel/jawOpen.obj" --target "$work/tiny.obj" --out "$work/tiny" --opening 5533 5517 \
  --report "$work/tiny.json"
tiny=$(awk -F': ' '/"opening"/ { gsub(",", "", $2); print $2 }' "$work/tiny.json")
echo "jawOpen lip opening on the 1e-6 target: $tiny (the cm target's, --align always: $cm cm)"
awk -v a="$tiny" -v b="$cm" 'BEGIN { r = a / (1e-6 * b); exit !(r > 0.999 && r < 1.001) }' ||
  fail "the 1e-6 target's opening $tiny is not 1e-6 x the cm target's $cm"
echo "OK"
