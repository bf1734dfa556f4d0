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

# The study charts (plotters) need a TrueType font; the counterpressure-map test draws one.
if ! ls /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf >/dev/null 2>&1 && [ -z "${JAMGRIP_FONT:-}" ]; then
  if command -v apt-get >/dev/null 2>&1; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq && $SUDO apt-get install -y -qq fonts-dejavu-core
  else
    echo "no font for the charts: install DejaVu Sans or set JAMGRIP_FONT to a .ttf file" >&2
    exit 1
  fi
fi

cargo test --release --workspace --locked
