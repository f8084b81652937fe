#!/usr/bin/env bash
# Regenerate the recorded-format fixtures from seeds with the project's own renderer.
# Run from the repository root: bash testdata/regenerate.sh
# Then refresh the golden angle files: UPDATE_GOLDEN=1 cargo test -p craneswing-bridge --test offline
set -euo pipefail
cargo build --release -p craneswing-bridge
B=target/release/craneswing
R=testdata/rig_small.toml
rm -rf testdata/sweep testdata/swing testdata/hard testdata/mono16
# Static angle sweep: 5×5 poses of ±0.15 rad, platform still, cameras synchronised.
$B render --rig $R --out testdata/sweep --sweep --seed 1
# A swing: test1 without control, 0.5 s from t = 0.9 s, noise σ = 2, unsynchronised cameras.
$B render --rig $R --out testdata/swing --scenario test1 --from 0.9 --seconds 0.5 --seed 2
# The hard one: clutter, low contrast, the cable hidden for 50 ms, one corrupt frame.
$B render --rig $R --out testdata/hard --scenario test2 --from 1.0 --seconds 0.4 --seed 3 \
  --clutter --contrast 0.2 --noise 3 --hide 1.2:1.25 --corrupt y:7
# 16-bit mono frames, camera x only (a single-view recording). (Colour frames are tested
# on frames the tests render themselves: 16-bit RGB noise does not compress.)
sed '/^\[camera.y\]/,/^translation/d' $R > testdata/rig_x_only.toml
$B render --rig testdata/rig_x_only.toml --out testdata/mono16 --scenario test2 --from 0.5 --seconds 0.1667 --seed 4 --bit-depth 16
du -sh testdata
