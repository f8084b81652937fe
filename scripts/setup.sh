#!/usr/bin/env bash
# Install what craneswing needs on a Debian machine, only what is missing:
# system packages (OpenCV, clang for bindgen, GStreamer plugins the tests use, a font for
# plots) and a Rust toolchain. Safe to run again; does nothing when all is present.
set -euo pipefail

PKGS=(libopencv-dev clang libclang-dev pkg-config fonts-dejavu-core xvfb xauth
      gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-tools)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "setup: not root and no sudo; install these yourself: ${PKGS[*]}" >&2
  fi
fi

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if command -v apt-get >/dev/null 2>&1; then
    echo "setup: installing ${missing[*]}" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "setup: no apt-get; please install: ${missing[*]}" >&2
  fi
fi

if ! command -v cargo >/dev/null 2>&1 && [ -x "$HOME/.cargo/bin/cargo" ]; then
  export PATH="$HOME/.cargo/bin:$PATH"
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: no cargo found; installing Debian's rustup (or cargo)" >&2
  $SUDO apt-get update -qq
  if DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq rustup >/dev/null 2>&1; then
    rustup default stable
  else
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq cargo rustc >/dev/null
  fi
fi
cargo --version >&2
