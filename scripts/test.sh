#!/usr/bin/env bash
# `make test`: formatting, lints (clippy -D warnings) and every test, built once.
#
# Clippy runs as the workspace's rustc wrapper (RUSTC_WORKSPACE_WRAPPER=clippy-driver) inside
# the test build itself, as `cargo clippy` does: the six workspace crates are linted while
# they are compiled for the tests and the benches, and the dependencies are built once, for
# the tests only. A separate `cargo clippy` checked every dependency a second time (58 s
# after the test build on a 2-core VM, 2026-12-25). The lints still fail the build on any
# warning, in every target, `#[cfg(test)]` code included. Where no clippy-driver is installed (Debian's own
# cargo), the lints run as a separate `cargo clippy`, or are skipped with a warning.
# A plain `cargo test` afterwards builds the workspace crates once more, beside these (the
# wrapper is part of their hash), never the dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."
CARGO=${CARGO:-cargo}

"$CARGO" fmt --all --check

driver=""
if command -v rustup >/dev/null 2>&1; then
  driver=$(rustup which clippy-driver 2>/dev/null || true)
fi
if [ -z "$driver" ]; then
  driver=$(command -v clippy-driver || true)
fi

if [ -n "$driver" ]; then
  # The argument separator is the one `cargo clippy` itself hands clippy-driver.
  export RUSTC_WORKSPACE_WRAPPER="$driver"
  export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
elif "$CARGO" clippy --version >/dev/null 2>&1; then
  "$CARGO" clippy --workspace --all-targets --profile test -- -D warnings
else
  echo "test: no clippy installed (rustup component add clippy); lints skipped" >&2
fi

# Tests and benches built (and linted) in one go; the benches are only built.
"$CARGO" test --workspace --all-targets --no-run

# Then the tests: every test binary, as many at a time as there are cores, each run in its
# package's folder as `cargo test` runs it, and the doc tests. `cargo test` runs the binaries
# one after another, so that one whose last test runs alone leaves cores idle. The slowest
# known binaries start first, the short ones fill in around them. The real-time ones
# (closed loops and robot links on loopback, paced by the wall clock) run last and alone, as
# under `cargo test`. Beside eight CPU hogs (`sh -c 'while :; do :; done'` ×8 on 2 cores):
# the robot links' absurd RSI correction may come late and be dropped as old by the
# protocol's rule (1 of 3 runs); the closed loops, since the virtual cameras skip the
# exposures they fall behind on, failed 1 run of 6, DRC's RMS swing lowered 1.55× where 1.6×
# is asked (before: `stale_swing_data_holds_the_reference_on_the_path` failed 6 runs of 6,
# with no stale tick left, as late frames came in a burst stamped "now", past the cameras'
# end; in a run of the whole binary 3 of the 9 tests failed).
# Each binary's output is printed whole when it ends; a failure fails the run after all
# have ended, and the failures are listed last.
jobs=$(nproc 2>/dev/null || echo 2)
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
SLOW_FIRST="drc_plus_guarantees bound cli drc_plus calibrate"
ALONE_LAST="closed_loop robot_links"
"$CARGO" test --workspace --no-run --message-format=json 2>/dev/null \
  | sed -n 's/.*"manifest_path":"\([^"]*\)\/Cargo.toml".*"profile":{[^}]*"test":true}.*"executable":"\([^"]*\)".*/\1 \2/p' \
  | while read -r dir exe; do
      name=$(basename "$exe")
      rank=99
      i=0
      for slow in $SLOW_FIRST; do
        i=$((i + 1))
        if [ "${name%-*}" = "$slow" ]; then rank=$i; fi
      done
      for alone in $ALONE_LAST; do
        if [ "${name%-*}" = "$alone" ]; then rank=alone; fi
      done
      echo "$rank $dir $exe"
    done > "$logs/all"
grep -v '^alone ' "$logs/all" | sort -n -s -k1,1 | cut -d' ' -f2- > "$logs/list"
echo "$PWD doc" >> "$logs/list"
grep '^alone ' "$logs/all" | cut -d' ' -f2- > "$logs/alone" || true
if [ "$(wc -l < "$logs/all")" -lt 2 ]; then
  echo "test: found no test binaries in cargo's output" >&2
  exit 1
fi

run_one() {
  local dir=$1 exe=$2 start=$SECONDS status=ok name
  name=$(basename "$exe")
  local log="$logs/$name.log"
  if [ "$exe" = doc ]; then
    (cd "$dir" && "$CARGO" test --workspace --doc) >"$log" 2>&1 || status=FAILED
  else
    (cd "$dir" && "$exe") >"$log" 2>&1 || status=FAILED
  fi
  {
    echo "     Running $name in ${dir#"$PWD"/} ($((SECONDS - start)) s): $status"
    cat "$log"
    if [ "$status" != ok ]; then echo "$name (${dir#"$PWD"/})" >> "$logs/failed"; fi
  } | flock "$logs/list" cat
  [ "$status" = ok ]
}
export -f run_one
export logs CARGO
start=$SECONDS
failed=0
xargs -P "$jobs" -L 1 bash -c 'run_one "$@"' _ < "$logs/list" || failed=1
xargs -P 1 -L 1 bash -c 'run_one "$@"' _ < "$logs/alone" || failed=1
if [ "$failed" != 0 ]; then
  echo "test: FAILED after $((SECONDS - start)) s:" >&2
  sed 's/^/  /' "$logs/failed" >&2
  exit 1
fi
echo "test: $(wc -l < "$logs/all") test binaries and the doc tests passed in $((SECONDS - start)) s ($jobs at a time, $(wc -l < "$logs/alone") alone)"
