#!/usr/bin/env bash
# Every command that writes a JSON report writes one of the schema docs/reports.md describes: run on
# the files `vebs demo` writes (no data needed), each report parses with python3's json module, has
# "schema": "vebs-report" and the version of docs/report-keys.json, every key that file lists as
# required for the command, and no key it does not list (required, optional or common); every
# part-pair object ("part_pairs" entries, "between") names its two parts with part_a <= part_b.
# Part names: vebs demo's labels.txt names its parts ('# part N name'); vebs transfer --parts on it
# (plain transfer, which has such pairs) prints the new skin/mouth_socket and skin/eye_socket pairs,
# the sums of its report's part pairs of those names, and per shape those are vebs demo's own counts
# for its plain transfer (another code path: the demo's pipeline); the same file without the names gives the
# whole-head total and says so; a malformed '# part' line fails before anything is written.
# --compare-plain: plain transfer's counts in the same run equal the separate --ve off run's.
# --threads 1 and 3 (the measuring in one block and in three): the same reports and results.
# A file name that is not UTF-8 and a report that cannot be written: below.
set -euo pipefail
src=$1 build=$2
cli=${VEBS_CLI:-$build/vebs}
work=$build/check_reports
keys=$src/docs/report-keys.json
command -v python3 > /dev/null || { echo "SKIP: no python3"; exit 77; }
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
run() { "$cli" "$@" > "$work/log" 2>&1 || { cat "$work/log"; fail "vebs $* exits $?"; }; }

d=$work/demo
run demo --out "$d"
cp "$d/report.json" "$work/demo.json"
rest=$d/template/neutral.obj
run transfer --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --out "$work/transfer" \
  --parts "$d/labels.txt" --quiet --report "$work/transfer.json" --compare-plain
cp "$work/log" "$work/compared.log"
# The measuring runs in blocks of shapes on the threads (one intersector each): with 1 thread and with
# 3 (three blocks, each from the target rest) the reports agree but for the timings and the thread
# count, and so do the results.
for t in 1 3; do
  run transfer --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --out "$work/threads$t" \
    --parts "$d/labels.txt" --quiet --report "$work/threads$t.json" --compare-plain --threads $t
done
diff -r "$work/threads1" "$work/threads3" > /dev/null || fail "--threads 1 and 3 write different results"
python3 -c 'import json, sys
def load(p):
    r = json.load(open(p)); r.pop("seconds"); r["options"].pop("threads"); return r
a, b = load(sys.argv[1]), load(sys.argv[2])
assert len(a["shapes"]) >= 3 and a == b, "the reports of --threads 1 and 3 differ"' "$work/threads1.json" "$work/threads3.json" ||
  fail "measuring in blocks: the reports of --threads 1 and 3 differ"
run transfer --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --out "$work/named" \
  --parts "$d/labels.txt" --ve off --quiet --report "$work/named.json" # plain transfer: pairs to count
cp "$work/log" "$work/named.log"
grep -v '^# part [0-9]' "$d/labels.txt" > "$work/unnamed.txt"
run transfer --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --out "$work/unnamed" \
  --parts "$work/unnamed.txt" --ve off --quiet
grep -q "unnamed.txt names no skin and mouth_socket or eye_socket part" "$work/log" || fail "unnamed parts: $(cat "$work/log")"
grep -q "^new intersecting pairs " "$work/log" || fail "unnamed parts: no whole-head total: $(cat "$work/log")"
! grep -q "^new skin/" "$work/log" || fail "unnamed parts name pairs: $(cat "$work/log")"
printf '# part 0x skin\n' > "$work/bad.txt"; cat "$work/unnamed.txt" >> "$work/bad.txt"
status=0
"$cli" transfer --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --out "$work/bad" \
  --parts "$work/bad.txt" > "$work/log" 2>&1 || status=$?
[ "$status" -eq 1 ] && grep -q "^vebs transfer: --parts .*bad.txt: line 1: '# part N name'" "$work/log" &&
  [ -z "$(ls "$work/bad" 2> /dev/null)" ] || fail "a malformed '# part' line: exit $status, $(cat "$work/log")"
# --compare-plain without virtual edges has nothing to compare: a usage error, before any loading.
status=0
"$cli" transfer --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --out "$work/bad" \
  --parts "$d/labels.txt" --ve off --compare-plain > "$work/log" 2>&1 || status=$?
[ "$status" -eq 2 ] && grep -q "^vebs transfer: --compare-plain .*drop --ve off" "$work/log" ||
  fail "--compare-plain with --ve off: exit $status, $(cat "$work/log")"
run check "$work/transfer/jawOpen.obj" --reference "$d/target.obj" --parts "$d/labels.txt" --between 0 2 \
  --report "$work/check.json"
printf '0 0\n500 500\n1500 1500\n3000 3000\n4500 4500\n6000 6000\n7000 7000\n' > "$work/markers.txt"
run correspond --source "$rest" --target "$d/target.obj" --markers "$work/markers.txt" --report "$work/correspond.json"
mkdir -p "$work/examples"
cp "$d/ve/jawOpen.obj" "$work/examples/open.obj"
cp "$d/ve/mouthSmile.obj" "$work/examples/smile.obj"
printf 'example,jawOpen,mouthSmile\nopen,1,0\nsmile,0,1\n' > "$work/weights.csv"
run rig --source-rest "$rest" --source-dir "$d/template" --target "$d/target.obj" --examples "$work/examples" \
  --weights "$work/weights.csv" --rounds 1 --out "$work/rig" --report "$work/rig.json"
run retarget --source-rest "$rest" --source-dir "$d/template" --target-dir "$work/transfer" \
  --target-rest "$d/target.obj" --weights "$work/weights.csv" --parts "$d/labels.txt" --out "$work/retarget" \
  --report "$work/retarget.json"
# A file name that is not UTF-8 (Latin-1 "caf\xe9") is written with U+FFFD for its byte, so the report
# stays UTF-8 JSON; a report that cannot be written (/dev/full) is an error naming it, exit 1.
odd=$work/caf$'\xe9'.obj
cp "$d/target.obj" "$odd"
run check "$odd" --report "$work/odd.json"
python3 -c 'import json, sys
mesh = json.load(open(sys.argv[1], encoding="utf-8"))["inputs"]["mesh"]
assert mesh.endswith("/caf\ufffd.obj"), mesh' "$work/odd.json" || fail "a non-UTF-8 file name in the report"
if [ -w /dev/full ]; then
  status=0
  "$cli" check "$odd" --report /dev/full > "$work/log" 2>&1 || status=$?
  [ "$status" -eq 1 ] && grep -q "^vebs check: writing the report /dev/full failed" "$work/log" ||
    fail "--report /dev/full: exit $status, $(cat "$work/log")"
fi

python3 - "$keys" "$work" <<'PY'
import json, re, sys
spec = json.load(open(sys.argv[1]))
work = sys.argv[2]

# The summary's named pairs against the report's.
summary = open(f"{work}/named.log").read()
transfer = json.load(open(f"{work}/named.json"))
for socket in ("mouth_socket", "eye_socket"):
    m = re.search(r"^new skin/%s +(\d+) over all shapes" % socket, summary, re.M)
    assert m, f"the summary names no skin/{socket} pairs:\n{summary}"
    want = sum(p["new_intersecting_pairs"] for s in transfer["shapes"] for p in s.get("part_pairs", [])
               if {p.get("name_a"), p.get("name_b")} == {"skin", socket})
    assert int(m.group(1)) == want, (socket, m.group(1), want)
    label = {"mouth_socket": 2, "eye_socket": 3}[socket]
    demo = {s["name"]: [p for p in s["part_pairs"] if p["part_b"] == label][0]["plain_new_intersecting_pairs"]
            for s in json.load(open(f"{work}/demo.json"))["shapes"]}
    ours = {s["name"].removesuffix(".obj"): sum(p["new_intersecting_pairs"] for p in s.get("part_pairs", [])
                                                 if (p["part_a"], p["part_b"]) == (0, label))
            for s in transfer["shapes"]}
    assert ours == demo, (socket, ours, demo)
    # --compare-plain: plain transfer solved in the same run (the solver without its edges) counts, per
    # shape and part pair, what the separate --ve off run counts; the summary prints their sum.
    compared = json.load(open(f"{work}/transfer.json"))
    plain = {(s["name"], p["part_a"], p["part_b"]): p["plain_new_intersecting_pairs"]
             for s in compared["shapes"] for p in s.get("part_pairs", [])}
    separate = {(s["name"], p["part_a"], p["part_b"]): p["new_intersecting_pairs"]
                for s in transfer["shapes"] for p in s.get("part_pairs", [])}
    assert {k: v for k, v in plain.items() if v} == {k: v for k, v in separate.items() if v}, (plain, separate)
    m = re.search(r"^new skin/%s +\d+ over all shapes.*; plain transfer (\d+) in" % socket,
                  open(f"{work}/compared.log").read(), re.M)
    assert m and int(m.group(1)) == want, (socket, m and m.group(1), want)
    print(f"transfer summary: new skin/{socket} {want}, as in the report and, per shape, vebs demo's plain counts")

def paths(value, prefix=""):
    """Every key of a report as a dotted path, array elements as [], an object of free keys as .*"""
    if isinstance(value, dict):
        for k, v in value.items():
            p = prefix + "." + k if prefix else k
            yield p
            yield from paths(v, p)
    elif isinstance(value, list):
        for v in value:
            yield from paths(v, prefix + "[]")

def documented(path, keys):
    if path in keys:
        return True
    head, _, _ = path.rpartition(".")
    return head + ".*" in keys

def part_pairs(value, key=None):
    if isinstance(value, dict):
        if key in ("between",) or (key == "part_pairs[]"):
            yield value
        for k, v in value.items():
            yield from part_pairs(v, k)
    elif isinstance(value, list):
        for v in value:
            yield from part_pairs(v, key + "[]" if key else None)

failures = []
for command, lists in spec["commands"].items():
    report = json.load(open(f"{work}/{command}.json"))
    if report.get("schema") != spec["schema"] or report.get("version") != spec["version"]:
        failures.append(f"{command}: schema {report.get('schema')!r} version {report.get('version')!r}")
    if report.get("command") != command:
        failures.append(f"{command}: \"command\" is {report.get('command')!r}")
    required = set(spec["common"]) | set(lists["required"])
    known = required | set(lists.get("optional", []))
    found = set(paths(report))
    for p in sorted(required - found):
        failures.append(f"{command}: lacks {p}, which docs/report-keys.json requires")
    for p in sorted(found):
        if not documented(p, known):
            failures.append(f"{command}: {p} is not in docs/report-keys.json")
    pairs = list(part_pairs(report))
    for pair in pairs:
        a, b = pair.get("part_a"), pair.get("part_b")
        if not (isinstance(a, int) and isinstance(b, int) and 0 <= a <= b):
            failures.append(f"{command}: a part pair without part_a <= part_b: {pair}")
    print(f"{command}: {len(found)} keys, {len(pairs)} part pairs")
if failures:
    print("FAIL:\n  " + "\n  ".join(failures))
    sys.exit(1)
print(f"{len(spec['commands'])} commands' reports match docs/report-keys.json (schema {spec['schema']}, version {spec['version']})")
PY
