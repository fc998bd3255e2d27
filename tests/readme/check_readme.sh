#!/usr/bin/env bash
# Fails when README.md's command reference differs from `nacre --help-all`; prints the difference.
set -euo pipefail
python3 - "$1" "$2" <<'PY'
import difflib, subprocess, sys
nacre, readme = sys.argv[1], sys.argv[2]
expected = subprocess.run([nacre, "--help-all"], capture_output=True, text=True, check=True).stdout.rstrip()
text = open(readme).read()
block = text.split("<!-- BEGIN COMMAND REFERENCE -->", 1)[1].split("<!-- END COMMAND REFERENCE -->", 1)[0]
actual = block.strip().removeprefix("```").removesuffix("```").strip("\n").rstrip()
if actual != expected:
    sys.stdout.writelines(difflib.unified_diff(actual.splitlines(True), expected.splitlines(True),
                                               "README.md", "nacre --help-all"))
    sys.exit("\nREADME.md's command reference is out of step with 'nacre --help-all': run scripts/update-readme")
print("README.md command reference matches nacre --help-all")
PY
