#!/usr/bin/env bash
# The one test command of the project (README "Set up"): every Rust test in release mode
# (physics tests integrate 1e5+ steps; [profile.test] is optimised too).
#
# It installs what it needs itself, so it runs the same on a fresh clone, in CI and by hand.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo is required (the machine's Rust toolchain)" >&2
  exit 1
fi

cargo test --release --workspace --locked
