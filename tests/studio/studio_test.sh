#!/usr/bin/env bash
# End-to-end test of the paint studio (docs/studio.md): bad input exits 2 before anything is served; then
# `nacre studio` on the Ershov pearl against the red pearl, in a folder of its own, checked from outside by
# studio_check.py: in headless Chromium (selenium) a slider is moved and the image and the ΔE00 table must
# change, the page saves both files; raw HTTP requests try each security rule.
# Needs chromium, chromium-driver and python3-selenium (scripts/setup): without them the test fails.
# NACRE_STUDIO_SCREENSHOT=PATH keeps the screenshot (docs/img/studio.png is made so).
# Usage: studio_test.sh NACRE DATA_DIR
source "$(dirname "$0")/../cli/lib.sh"
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3
[[ -x $py ]] || py=python3
paint=$data/paints/ershov_pearl_over_blue.json

expect_bad "^nacre: --port 'localhost:http': expected \[HOST:\]PORT" studio --paint "$paint" --port localhost:http
expect_bad "^nacre: --port: cannot listen on 192.0.2.1 port 0" studio --paint "$paint" --port 192.0.2.1:0 \
  --resolution-deg 8 --quadrature 2 --wavelength-step 40
expect_bad "^nacre: .*nope.json" studio --paint "$tmp/nope.json"
expect_bad "^nacre: --dir '$tmp/none': not a folder" studio --paint "$paint" --dir "$tmp/none"
echo '{"schema": "nacre.paint/1", "layers": []}' >"$tmp/bad.json"
expect_bad "^nacre: $tmp/bad.json: layers" studio --paint "$tmp/bad.json"

mkdir -p "$tmp/work" "$tmp/outside"
"$nacre" studio --paint "$paint" --reference "$data/paints/red_pearl_over_black.json" --dir "$tmp/work" \
  --port 127.0.0.1:0 >"$tmp/studio.out" 2>"$tmp/studio.err" &
pid=$!
url=
for _ in $(seq 300); do
  url=$(sed -n 's|^studio: \(http://127.0.0.1:[0-9]*/\)$|\1|p' "$tmp/studio.err")
  [[ -n $url ]] && break
  sleep 0.1
done
if [[ -z $url ]]; then
  echo "FAIL: nacre studio printed no address: $(cat "$tmp/studio.err")"
  kill "$pid" 2>/dev/null
  exit 1
fi
"$py" "$here/studio_check.py" --url "$url" --dir "$tmp/work" --outside "$tmp/outside" --nacre "$nacre" \
  --paint "$paint" --screenshot "${NACRE_STUDIO_SCREENSHOT:-$tmp/studio.png}" || fail=1
kill -TERM "$pid"
wait "$pid"
rc=$?
[[ $rc == 0 ]] || { echo "FAIL: nacre studio exited $rc after SIGTERM: $(cat "$tmp/studio.err")"; fail=1; }
exit $fail
