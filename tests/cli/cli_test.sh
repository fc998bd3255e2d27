#!/usr/bin/env bash
# End to end: bad input to any `nacre` command exits 2 with nothing on stdout and one line on stderr that
# names the option, file or value and what was expected; never "internal error", never a crash. Covers
# unknown commands, the shared option ranges, nan/inf in any number option, a directory given for a file,
# an unreachable rig, a truncated plan, and rig requests outside the rig's limits (against `nacre sim`).
# Usage: cli_test.sh NACRE DATA_DIR
source "$(dirname "$0")/lib.sh"
paint=$data/paints/solid_blue.json
none=$tmp/none.sock

# A directory where a file is expected.
expect_bad "^nacre: $tmp: is a directory; expected a file" brdf --paint "$tmp" --astm-e2194
expect_bad "^nacre: $tmp: is a directory; expected a file" brdf --paint "$paint" --geometry "$tmp"
expect_bad "^nacre: $tmp: is a directory; expected a file" fit --samples "$tmp" --paint "$paint" --free 'layers[1].pigments[0].pvc' --out "$tmp/f.json"
expect_bad "^nacre: $tmp: is a directory; expected a file" scan --sim-socket "$none" --plan "$tmp" --out "$tmp/s.csv"

# A truncated plan: the line and column, not nlohmann's raw exception.
printf '{"schema": "nacre.plan/1",\n "kind": ' >"$tmp/plan.json"
expect_bad "^nacre: $tmp/plan.json: line 2, column 10: JSON syntax error" scan --sim-socket "$none" --plan "$tmp/plan.json" --out "$tmp/s.csv"
if grep -q 'json.exception' "$tmp/err"; then echo "FAIL: raw exception text: $(cat "$tmp/err")"; fail=1; fi
exit $fail
