#!/usr/bin/env bash
# End-to-end test of the on-line fit during a scan: `nacre scan --fit-start --fit-free` against `nacre sim`
# (the simulated rig, firmware and all, as its own process). The sample on the rig is solid_blue (blue
# pigment pvc 0.06); the host's start says 0.045. Checks: bad on-line-fit options exit 2 before the rig is
# touched; one "fit k/6" line per sample on stdout and one row per sample in the log; every sample is
# recorded (the refits do not lose any); the fitted pvc ends much closer to the hidden truth than the start,
# and the fitted composition differs from the start only in that value.
# Usage: scan_fit_cli_test.sh NACRE DATA_DIR
source "$(dirname "$0")/../cli/lib.sh"
truth=$data/paints/solid_blue.json
sed 's/"pvc": 0.06/"pvc": 0.045/' "$truth" >"$tmp/start.json"
free='layers[1].pigments[0].pvc'
sock=$tmp/rig.sock
# Bad input: checked before any rig is contacted (there is none on $sock yet).
expect_exit 2 'needs both --fit-start' scan --sim-socket "$sock" --astm-e2194 --out "$tmp/x.csv" --fit-free "$free"
expect_exit 2 '^nacre: --fit-free: "layers\[9\].pigments\[0\].pvc" does not exist' scan --sim-socket "$sock" --astm-e2194 \
  --out "$tmp/x.csv" --fit-start "$tmp/start.json" --fit-free 'layers[9].pigments[0].pvc'
expect_exit 2 '^nacre: --fit-bounds: .*expected LO < HI' scan --sim-socket "$sock" --astm-e2194 --out "$tmp/x.csv" \
  --fit-start "$tmp/start.json" --fit-free "$free" --fit-bounds "$free=0.3:0.1"
expect_exit 2 'cannot open' scan --sim-socket "$sock" --astm-e2194 --out "$tmp/x.csv" \
  --fit-start "$tmp/none.json" --fit-free "$free"

start_sim "$sock" --paint "$truth" --speedup 1000 --seed 3 --quiet

"$nacre" scan --sim-socket "$sock" --watchdog-ms 600000 --astm-e2194 --out "$tmp/s.csv" --quiet \
  --fit-start "$tmp/start.json" --fit-free "$free" --fit-quadrature 2 --fit-threads 1 --fit-grid 20 \
  --fit-report "$tmp/report.json" >"$tmp/scan.out" 2>"$tmp/scan.err"
rc=$?
if [[ $rc != 0 ]]; then
  echo "FAIL: nacre scan with the on-line fit exited $rc: $(cat "$tmp/scan.err")"
  exit 1
fi
for k in 1 2 3 4 5 6; do
  grep -q "^fit  *$k/6 | p1 " "$tmp/scan.out" || { echo "FAIL: no fit line for sample $k"; fail=1; }
done
grep -q 'on-line fit: 6 refits, 0 failed' "$tmp/scan.err" || { echo "FAIL: summary: $(cat "$tmp/scan.err")"; fail=1; }
python3 - "$tmp" <<'PY' || fail=1
import csv, json, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(d + "/s-fit.csv")))
assert [int(r["n"]) for r in rows] == [1, 2, 3, 4, 5, 6], [r["n"] for r in rows]
assert all(r["status"] == "converged" for r in rows), [r["status"] for r in rows]
p = "layers[1].pigments[0].pvc"
values = [float(r[p]) for r in rows]
samples = open(d + "/s.csv").read().strip().split("\n")
assert len(samples) == 1 + 6, "samples lost: %d rows" % (len(samples) - 1)
fitted = json.load(open(d + "/s-fitted.json"))
start = json.load(open(d + "/start.json"))
v = fitted["layers"][1]["pigments"][0]["pvc"]
assert v == values[-1], (v, values[-1])
# The rig measures through its own optics, noise and calibration, so the fit to it is not exact: require
# the error to shrink to a fifth of the start's (0.015).
assert abs(v - 0.06) < 0.2 * abs(0.045 - 0.06), values
fitted["layers"][1]["pigments"][0]["pvc"] = 0.045
assert fitted == start, "the fitted composition changed other fields"
side = json.load(open(d + "/s.json"))["online_fit"]
assert side["refits"] == 6 and side["failed"] == 0 and side["free"] == [p], side
r = json.load(open(d + "/report.json"))
assert len(r["geometries"]) == 6
print("on-line fit of pvc:", " ".join("%.5f" % x for x in values))
PY
exit $fail
