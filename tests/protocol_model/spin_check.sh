#!/bin/sh
# Checks the link protocol's model (firmware-host/protocol/link.pml) with Spin, exhaustively, at the bounds
# below, and requires the three mutants to fail. Usage: spin_check.sh MODEL. docs/protocol.md, "The checked
# model", has the configurations' sizes and what each covers.
set -eu
model=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
command -v spin > /dev/null || { echo "spin_check: spin is not installed (scripts/setup installs Debian's spin)"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
failures=0

# check NAME EXPECT KIND [-D...]: EXPECT is "holds" or a text the failure must show; KIND safety or parks.
check() {
  name=$1 expect=$2 kind=$3
  shift 3
  if ! spin "$@" -a "$model" > spin.out 2>&1; then
    cat spin.out
    echo "FAIL $name: spin could not read the model"
    failures=$((failures + 1))
    return
  fi
  if [ "$kind" = safety ]; then
    cc -O2 -w -DSAFETY -DNOCLAIM -o pan pan.c
    ./pan -m100000 -w24 > pan.out 2>&1 || true
  else
    cc -O2 -w -o pan pan.c
    ./pan -a -f -m100000 -w24 -N parks > pan.out 2>&1 || true
  fi
  errors=$(sed -n 's/.*errors: \([0-9][0-9]*\).*/\1/p' pan.out)
  states=$(sed -n 's/^ *\([0-9e+.]*\) states, stored.*/\1/p' pan.out)
  if grep -q 'max search depth too small' pan.out; then
    echo "FAIL $name: the search was cut at its depth bound (raise -m)"
    failures=$((failures + 1))
  elif [ "$expect" = holds ]; then
    if [ "$errors" = 0 ]; then
      echo "ok   $name: holds ($states states, $*)"
    else
      grep -E '^pan:' pan.out | head -3
      echo "FAIL $name: $errors error(s) ($*)"
      failures=$((failures + 1))
    fi
  else
    if [ "${errors:-0}" -gt 0 ] && grep -qF "$expect" pan.out; then
      echo "ok   $name: fails as it must ($(grep -m1 -E '^pan:[0-9]' pan.out))"
    else
      grep -E '^pan:' pan.out | head -3
      echo "FAIL $name: expected a failure showing '$expect', got $errors error(s)"
      failures=$((failures + 1))
    fi
  fi
}

# At most once, exactly once, no deadlock: two geometries through a reconnect and a link fault.
check scan holds safety -DGEOMETRIES=2 -DMODEL_SCAN_ATTEMPTS=1 -DMODEL_ATTEMPTS=2 -DMAX_RECONNECTS=1 -DMAX_FAULTS=1
# Every retry of the code's client (ATTEMPTS), through a reconnect and a link fault.
check retries holds safety -DGEOMETRIES=1 -DMODEL_SCAN_ATTEMPTS=1 -DMAX_RECONNECTS=1 -DMAX_FAULTS=1
# Every attempt of the code's scanner at one geometry (SCAN_ATTEMPTS), with a link fault.
check geometry-attempts holds safety -DGEOMETRIES=1 -DMODEL_ATTEMPTS=2 -DMAX_RECONNECTS=0 -DMAX_FAULTS=1
# The watchdog parks a silent host's rig.
check parks holds parks -DGEOMETRIES=1 -DMODEL_SCAN_ATTEMPTS=1 -DMODEL_ATTEMPTS=2 -DMAX_RECONNECTS=1 -DMAX_FAULTS=1
# Mutants: without the replay cache a retry is executed twice; a host that does not match sequence numbers
# takes a stale answer for a new request; without the watchdog a silent host's rig never parks.
check no-replay-cache 'assertion violated (executed[r]<=1)' safety -DNO_REPLAY_CACHE \
  -DGEOMETRIES=2 -DMODEL_SCAN_ATTEMPTS=1 -DMODEL_ATTEMPTS=2 -DMAX_RECONNECTS=1 -DMAX_FAULTS=1
check host-ignores-seq 'assertion violated ((rr==r)&&(rk==key))' safety -DHOST_IGNORES_SEQ \
  -DGEOMETRIES=2 -DMODEL_SCAN_ATTEMPTS=1 -DMODEL_ATTEMPTS=2 -DMAX_RECONNECTS=1 -DMAX_FAULTS=1
check no-watchdog 'acceptance cycle' parks -DNO_WATCHDOG \
  -DGEOMETRIES=1 -DMODEL_SCAN_ATTEMPTS=1 -DMODEL_ATTEMPTS=2 -DMAX_RECONNECTS=1 -DMAX_FAULTS=1

[ "$failures" = 0 ] || { echo "spin_check: $failures check(s) failed"; exit 1; }
