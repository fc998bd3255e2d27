#!/usr/bin/env bash
# End-to-end test of the live dashboard: `nacre scan --dashboard 127.0.0.1:0` against `nacre sim` (its own
# process) with --compare and the on-line fit, the page followed in headless Chromium (selenium) from
# mid-scan to the end, its security rules tried with raw HTTP requests while the scan runs
# (dashboard_check.py says what is checked). Bad --dashboard input exits 2 before the rig is reached.
# Needs chromium, chromium-driver and python3-selenium (scripts/setup): without them the test fails.
# NACRE_DASHBOARD_SCREENSHOT=PATH keeps the screenshot (docs/img/dashboard.png is made so).
# Usage: dashboard_test.sh NACRE DATA_DIR
source "$(dirname "$0")/../cli/lib.sh"
here=$(cd "$(dirname "$0")" && pwd)
# Debian's python3 (with python3-selenium), not another one first on PATH.
py=/usr/bin/python3
[[ -x $py ]] || py=python3
sock=$tmp/rig.sock
truth=$data/paints/solid_blue.json
sed 's/"pvc": 0.06/"pvc": 0.045/' "$truth" >"$tmp/start.json"
free='layers[1].pigments[0].pvc'
printf '%s\n' '{"schema":"nacre.plan/1","name":"dashboard test sweep","kind":"in-plane","theta_i_deg":45,' \
  '"theta_o_min_deg":-70,"theta_o_max_deg":70,"step_deg":10}' >"$tmp/plan.json"

expect_bad "^nacre: --dashboard 'localhost:http': expected \[HOST:\]PORT" scan --sim-socket "$sock" --astm-e2194 \
  --out "$tmp/x.csv" --dashboard localhost:http
expect_bad "^nacre: --dashboard '70000': expected" scan --sim-socket "$sock" --astm-e2194 --out "$tmp/x.csv" --dashboard 70000
expect_bad '^nacre: --dashboard: cannot listen on 192.0.2.1 port 0' scan --sim-socket "$sock" --astm-e2194 \
  --out "$tmp/x.csv" --dashboard 192.0.2.1:0
expect_bad '^nacre: scan: --dashboard-linger needs --dashboard' scan --sim-socket "$sock" --astm-e2194 --out "$tmp/x.csv" \
  --dashboard-linger 5
[[ -e $tmp/x.db ]] && { echo "FAIL: a refused scan left a store behind"; fail=1; }

start_sim "$sock" --paint "$truth" --speedup 60 --seed 5 --quiet
"$nacre" scan --sim-socket "$sock" --watchdog-ms 600000 --plan "$tmp/plan.json" --out "$tmp/s.csv" --quiet \
  --compare "$tmp/start.json" --fit-start "$tmp/start.json" --fit-free "$free" --fit-quadrature 2 --fit-grid 20 \
  --fit-report "$tmp/report.json" --dashboard 127.0.0.1:0 --dashboard-linger 120 >"$tmp/scan.out" 2>"$tmp/scan.err" &
scan_pid=$!
url=
for _ in $(seq 100); do
  url=$(sed -n 's|^dashboard: \(http://127.0.0.1:[0-9]*/\)$|\1|p' "$tmp/scan.err")
  [[ -n $url ]] && break
  sleep 0.1
done
if [[ -z $url ]]; then
  echo "FAIL: nacre scan printed no dashboard address: $(cat "$tmp/scan.err")"
  kill "$scan_pid" 2>/dev/null
  exit 1
fi
"$py" "$here/dashboard_check.py" --url "$url" --dir "$tmp" --nacre "$nacre" --scan-pid "$scan_pid" \
  --screenshot "${NACRE_DASHBOARD_SCREENSHOT:-$tmp/dashboard.png}" || fail=1
# The check ends the linger with SIGTERM: the scan itself must have succeeded.
wait "$scan_pid"
rc=$?
if [[ $rc != 0 ]]; then
  echo "FAIL: nacre scan --dashboard exited $rc: $(cat "$tmp/scan.err")"
  fail=1
fi
grep -q 'on-line fit: [1-9][0-9]* refits, 0 failed' "$tmp/scan.err" || { echo "FAIL: $(cat "$tmp/scan.err")"; fail=1; }
exit $fail
