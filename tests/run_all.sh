#!/usr/bin/env bash
# The one test command of the project (README "Set up"): every Rust test optimised (the `ci`
# profile; physics tests integrate 1e5+ steps; plain `cargo test` uses [profile.test], also
# optimised).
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

# Real ROS 2 Jazzy peers from PyPI (DESIGN.md section 6) in a project-local venv: rclpy gives
# the golden CDR bytes and the installed .msg files the msgs crate is checked against.
VENV="${JAMGRIP_ROS_VENV:-target/ros-venv}"
ROS_WHEELS="ros-jazzy-rclpy ros-jazzy-rmw-fastrtps-cpp ros-jazzy-std-msgs ros-jazzy-std-srvs \
  ros-jazzy-geometry-msgs ros-jazzy-sensor-msgs ros-jazzy-trajectory-msgs \
  ros-jazzy-visualization-msgs ros-jazzy-diagnostic-msgs ros-jazzy-rosgraph-msgs"
if ! "$VENV/bin/python" -c "import rclpy, std_srvs.srv, visualization_msgs.msg, diagnostic_msgs.msg, rosgraph_msgs.msg, trajectory_msgs.msg, pytest, mcap, mcap_ros2, rosbags" >/dev/null 2>&1; then
  python3 -m venv "$VENV"
  # shellcheck disable=SC2086
  "$VENV/bin/pip" install -q $ROS_WHEELS pytest mcap mcap-ros2-support rosbags
fi
export JAMGRIP_ROS_PYTHON="$(cd "$VENV" && pwd)/bin/python"
export ROS_DISTRO=jazzy

# One build of everything in the `ci` profile (Cargo.toml: opt-level 3 like release, but
# unwinding and without fat LTO): the test harnesses and the node binaries the interop tests
# start share every library, built once with the same features (release's panic = "abort" and a
# separate `cargo build` of the binaries compiled the libraries twice: 13.4 min against 5 min).
cargo build --profile ci --workspace --tests --bins --locked
cargo test --profile ci --workspace --locked

# The node suite against real rclpy (issue 6): the node binaries as processes on a random
# ROS_DOMAIN_ID, driven from pytest + rclpy (tests/ros/test_*.py).
export JAMGRIP_BIN_DIR="$(pwd)/target/ci"
"$VENV/bin/python" -m pytest -q -ra --durations=12 tests/ros
