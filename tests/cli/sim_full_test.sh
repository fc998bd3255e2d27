#!/usr/bin/env bash
# `nacre sim --model full`: a sample with physics of its own (the full Monte Carlo model with explicit
# flakes, traced through the rig's source and detector cones) behind a cache on disk. Checks: bad options
# exit 2 with one line; --prefill-plan computes the plan's geometries and a scan measures exactly the
# model's values (the rig adds no second aperture average); a restarted simulator reads them back
# without computing; a geometry that was not prefilled is computed while the host waits, not lost.
# Usage: sim_full_test.sh NACRE DATA_DIR
source "$(dirname "$0")/lib.sh"
paint=$data/paints/silver_metallic.json
sock=$tmp/rig.sock
cache=$tmp/cache

expect_bad '^nacre: --target-rel-error: 0 is not in (0, 0.5\]' sim --socket "$sock" --paint "$paint" --model full --target-rel-error 0
expect_bad '^nacre: --prefill-astm, --prefill-plan, --cache and --no-cache go with --model full' sim --socket "$sock" --paint "$paint" --prefill-astm
expect_bad '^nacre: --threads: -1 is not in \[0, 1024\]' sim --socket "$sock" --paint "$paint" --model full --threads -1
expect_bad '^nacre: --prefill-astm and --prefill-plan keep their values in the cache; drop --no-cache' sim --socket "$sock" --paint "$paint" --model full --no-cache --prefill-astm
echo x >"$tmp/file"
expect_bad "^nacre: --cache: cache directory $tmp/file/c: cannot be created" sim --socket "$sock" --paint "$paint" --model full --cache "$tmp/file/c"
expect_bad "^nacre: --prefill-plan: $tmp/none.json: cannot open" sim --socket "$sock" --paint "$paint" --model full --cache "$cache" --prefill-plan "$tmp/none.json"

echo '{"schema":"nacre.plan/1","kind":"list","geometries":[[45,0,30,180],[45,0,0,0]]}' >"$tmp/plan.json"
echo '{"schema":"nacre.plan/1","kind":"list","geometries":[[45,0,30,180],[45,0,60,180]]}' >"$tmp/more.json"
# A 10 % statistical error keeps this test short; the default is 1 %.
full=(--paint "$paint" --model full --target-rel-error 0.1 --cache "$cache" --speedup 1000 --seed 3)
start_sim "$sock" "${full[@]}" --prefill-plan "$tmp/plan.json"
grep -q 'full-model cache: 0 read, 2 computed' "$tmp/sim.err" || { echo "FAIL: first prefill: $(tail -c 300 "$tmp/sim.err")"; fail=1; }
scan() {
  "$nacre" scan --sim-socket "$sock" --watchdog-ms 600000 --plan "$1" --out "$2" --quiet >"$tmp/scan.out" 2>"$tmp/scan.err" ||
    { echo "FAIL: scan of $1: $(cat "$tmp/scan.err")"; fail=1; }
}
scan "$tmp/plan.json" "$tmp/a.csv"
kill -TERM "$sim_pid"; wait "$sim_pid"; rm -f "$sock"

start_sim "$sock" "${full[@]}" --prefill-plan "$tmp/plan.json"
grep -q 'full-model cache: 2 read, 0 computed' "$tmp/sim.err" || { echo "FAIL: restart: $(tail -c 300 "$tmp/sim.err")"; fail=1; }
scan "$tmp/more.json" "$tmp/b.csv"
grep -q '0 geometries retried' "$tmp/scan.out" "$tmp/scan.err" || { echo "FAIL: retries: $(cat "$tmp/scan.err")"; fail=1; }
kill -TERM "$sim_pid"; wait "$sim_pid"; sim_pid=

python3 - "$tmp" <<'PY' || fail=1
import csv, glob, sys
d = sys.argv[1]
entries = {}
for path in glob.glob(d + "/cache/*.brdf"):
    lines = open(path).read().split("\n")
    cells = next(l for l in lines if l.startswith("cells of "))
    start = next(i for i, l in enumerate(lines) if l.startswith("values ")) + 1
    n = int(lines[start - 1].split()[1])
    entries[cells.split(" wo ")[1]] = [float(l.split()[0]) for l in lines[start:start + n]]
assert sorted(entries) == ["0 0", "1200 3600", "600 3600"], sorted(entries)  # 0°; 30° and 60° at phi 180°
for name in ("a", "b"):
    for r in csv.DictReader(open("%s/%s.csv" % (d, name))):
        model = entries["%d %d" % (round(float(r["theta_o"]) / 0.05), 3600 if float(r["theta_o"]) else 0)]
        nm = [k for k in r if k.startswith("f_")]
        assert len(nm) == len(model), (len(nm), len(model))
        measured = sum(float(r[k]) for k in nm) / len(nm)
        u = sum(float(r["u_" + k[2:]]) for k in nm) / len(nm)
        expected = sum(model) / len(model)
        # The rig's noise and calibration only: its standard uncertainty is about 0.25 % here.
        assert abs(measured - expected) < 4 * u + 1e-3 * expected, (name, r["theta_o"], measured, expected, u)
print("full-model sample measured as computed:", len(entries), "entries")
PY
exit $fail
