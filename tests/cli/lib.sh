# Shared by the shell tests that run the `nacre` tool (tests/cli/cli_test.sh, tests/fit/*cli_test.sh):
#   source lib.sh NACRE DATA_DIR   sets nacre, data, tmp (removed at exit, with any simulator started), fail=0
#   expect_exit CODE PATTERN args...  exit CODE, PATTERN in stderr or stdout
#   expect_bad PATTERN args...        exit 2, empty stdout, one stderr line matching PATTERN
#   expect_ok PATTERN args...         exit 0, stdout matching PATTERN
#   start_sim SOCKET args...          `nacre sim --socket SOCKET args...` in the background, waits for it
#                                     to listen (up to 120 s while it runs)
# A failed expectation prints a FAIL line and sets fail=1; the test ends with `exit $fail`.
set -u
nacre=$1
data=$2
tmp=$(mktemp -d)
sim_pid=
fail=0
lib_cleanup() {
  [[ -n $sim_pid ]] && { kill -TERM "$sim_pid" 2>/dev/null; wait "$sim_pid" 2>/dev/null; }
  [[ -n ${KEEP_TMP:-} ]] && echo "kept $tmp" || rm -rf "$tmp"
}
trap lib_cleanup EXIT
run_nacre() {
  "$nacre" "$@" >"$tmp/out" 2>"$tmp/err"
}
expect_exit() {
  local code=$1 pattern=$2
  shift 2
  run_nacre "$@"
  local got=$?
  if [[ $got != "$code" ]] || ! grep -q -- "$pattern" "$tmp/err" "$tmp/out"; then
    echo "FAIL: nacre $* -> exit $got (expected $code), stderr: $(cat "$tmp/err")"
    fail=1
  fi
}
expect_bad() {
  local pattern=$1
  shift
  run_nacre "$@"
  local got=$?
  if [[ $got != 2 ]] || [[ -s $tmp/out ]] || [[ $(wc -l <"$tmp/err") != 1 ]] || ! grep -q -- "$pattern" "$tmp/err"; then
    echo "FAIL: nacre $* -> exit $got (expected 2, one line matching '$pattern'), stdout: $(head -c 300 "$tmp/out"), stderr: $(cat "$tmp/err")"
    fail=1
  fi
}
expect_ok() {
  local pattern=$1
  shift
  run_nacre "$@"
  local got=$?
  if [[ $got != 0 ]] || ! grep -q -- "$pattern" "$tmp/out"; then
    echo "FAIL: nacre $* -> exit $got (expected 0, stdout matching '$pattern'), stderr: $(cat "$tmp/err")"
    fail=1
  fi
}
start_sim() {
  local socket=$1
  shift
  "$nacre" sim --socket "$socket" "$@" >"$tmp/sim.out" 2>"$tmp/sim.err" &
  sim_pid=$!
  # Up to 120 s while it runs: a full-model simulator computes its prefill before it listens, which takes
  # well over 10 s on a loaded machine.
  for _ in $(seq 1200); do [[ -S $socket ]] && break; kill -0 "$sim_pid" 2>/dev/null || break; sleep 0.1; done
  [[ -S $socket ]] || { echo "FAIL: the simulated rig did not start: $(cat "$tmp/sim.err")"; exit 1; }
}
