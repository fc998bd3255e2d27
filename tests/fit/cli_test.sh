#!/usr/bin/env bash
# End-to-end test of `nacre fit` and `nacre fit-synth`: bad input exits 2 with one line naming the problem;
# a small fit (coarse fast model, 6 ASTM geometries) recovers a pigment pvc and writes FITTED.json whose
# other fields are those of the start. Usage: cli_test.sh NACRE DATA_DIR
source "$(dirname "$0")/../cli/lib.sh"
paint=$data/paints/solid_blue.json
fast="--quadrature 2 --aperture-rings 0 --threads 1"
expect_exit 0 "wrote 6 samples" fit-synth --paint "$paint" --geometries astm --u 0.01 --seed 3 $fast --out "$tmp/s.csv"
[[ -f $tmp/s.json ]] || { echo "FAIL: no sidecar"; fail=1; }
base=(fit --samples "$tmp/s.csv" --paint "$paint" --out "$tmp/fitted.json" $fast --starts 1)
expect_exit 2 'layers\[7\].pigments\[0\].pvc" does not exist' "${base[@]}" --free 'layers[7].pigments[0].pvc'
expect_exit 2 '"layers\[1\].name" is string' "${base[@]}" --free 'layers[1].name'
expect_exit 2 'expected LO < HI' "${base[@]}" --free 'layers[1].pigments[0].pvc' --bounds 'layers[1].pigments[0].pvc=0.3:0.1'
expect_exit 2 'not one of the --free' "${base[@]}" --free 'layers[1].pigments[0].pvc' --bounds 'layers[1].pigments[1].pvc=0:1'
expect_exit 2 'space' "${base[@]}" --free 'layers[1].pigments[0].pvc' --space xyz
expect_exit 2 'cannot open' fit --samples "$tmp/none.csv" --paint "$paint" --free 'layers[1].pigments[0].pvc' --out "$tmp/f.json"
printf 'theta_i,phi_i,theta_o,phi_o,f_500\n45,0,45,180,0.1\n' >"$tmp/bad.csv"
expect_exit 2 'no matching "u_500"' fit --samples "$tmp/bad.csv" --paint "$paint" --free 'layers[1].pigments[0].pvc' --out "$tmp/f.json"
# A value outside the stated range: exit 2 naming the row and column (it made the solver's cost nan).
awk -F, -v OFS=, 'NR == 3 { $5 = "1e300" } { print }' "$tmp/s.csv" >"$tmp/huge.csv"
expect_exit 2 'huge.csv: data row 2, f_380 = 1e+300 is outside' fit --samples "$tmp/huge.csv" --paint "$paint" \
  --free 'layers[1].pigments[0].pvc' --out "$tmp/f.json" $fast --starts 1
# Every row given twice: refused (the uncertainties would have shrunk by sqrt(2); docs/fit.md).
{ cat "$tmp/s.csv"; tail -n +2 "$tmp/s.csv"; } >"$tmp/twice.csv"
cp "$tmp/s.json" "$tmp/twice.json"
expect_exit 2 'twice.csv: data row 7 repeats the geometry of data row 1' fit --samples "$tmp/twice.csv" \
  --paint "$paint" --free 'layers[1].pigments[0].pvc' --out "$tmp/f.json" $fast --starts 1
# A real fit: the start has pvc 0.06 (the truth); start it at 0.05 and expect 0.06 back within 3 sigma.
sed 's/"pvc": 0.06/"pvc": 0.05/' "$paint" >"$tmp/start.json"
expect_exit 0 'layers\[1\].pigments\[0\].pvc' fit --samples "$tmp/s.csv" --paint "$tmp/start.json" --out "$tmp/fitted.json" \
  --report "$tmp/report.json" $fast --starts 1 --free 'layers[1].pigments[0].pvc'
python3 - "$tmp" <<'PY' || fail=1
import json, sys
d = sys.argv[1]
r = json.load(open(d + "/report.json"))
f = json.load(open(d + "/fitted.json"))
s = json.load(open(d + "/start.json"))
p = r["parameters"][0]
assert abs(p["value"] - 0.06) <= 3 * p["uncertainty"], p
assert f["layers"][1]["pigments"][0]["pvc"] == p["value"]
f["layers"][1]["pigments"][0]["pvc"] = s["layers"][1]["pigments"][0]["pvc"]
assert f == s, "FITTED.json changed other fields"
PY
exit $fail
