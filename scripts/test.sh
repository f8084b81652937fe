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

# Tests and benches built (and linted) in one go, then run; the benches are only built.
"$CARGO" test --workspace --all-targets --no-run
"$CARGO" test --workspace
