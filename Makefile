# craneswing: two commands do all the set-up on a fresh Debian machine.
#   make demo   run the main job on simulated inputs (no hardware), plots in out/demo
#   make test   build and pass every test
SHELL := /bin/bash
export PATH := $(HOME)/.cargo/bin:$(PATH)
CARGO ?= cargo
OUT ?= out/demo
BIN := target/release/craneswing

.PHONY: setup demo test bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	$(CARGO) build --release -p craneswing-bridge
	@mkdir -p $(OUT)
	$(BIN) simulate --scenario test1 --out $(OUT)
	$(BIN) simulate --scenario test1 --obstacle --controller off,drc --out $(OUT)
	$(BIN) simulate --scenario test2 --out $(OUT)
	$(BIN) render --rig testdata/rig_default.toml --scenario test1 --from 0.2 --seconds 2 --out $(OUT)/recording
	$(BIN) offline $(OUT)/recording --overlay $(OUT)/overlay --stats
	$(BIN) demo --scenario test2 --controller off,drc,drc-plus --out $(OUT)
	$(BIN) simulate --sweep --random-cases 12 --out $(OUT)/sweep
	$(BIN) demo --scenario test1 --obstacle --controller drc --out $(OUT)
	$(BIN) demo --scenario test1 --controller off,drc --link rsi --realtime
	@echo "plots, CSV time series, a synthetic recording, its overlays and the closed-loop demo in $(OUT)/"

# fmt first (cheap, fails fast); then scripts/test.sh builds the tests and the benches with
# clippy as the workspace crates' compiler wrapper, so the lints (-D warnings) cost no second
# pass over the dependencies, and runs the tests. Build scripts have their debuginfo stated
# (Cargo.toml, [profile.dev.build-override]), so the tests and the benches share one run of
# OpenCV's build script (bindgen and the C++ wrapper). Check that they still do with
# `cargo clean; make test`: it must print `Compiling opencv-binding-generator` only once.
test: setup
	CARGO=$(CARGO) bash scripts/test.sh

bench: setup
	$(CARGO) bench -p craneswing-benches

clean:
	$(CARGO) clean
	rm -rf out
