#!/usr/bin/env bash
# The project's test command: every Rust test (unit, integration, doc) in one release build.
# Run from anywhere; it installs nothing by hand-made state, only what cargo fetches.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -d ../shared/data/movingai ]; then
  echo "error: ../shared/data (the benchmark maps) must sit beside this checkout" >&2
  exit 1
fi

# Release: the optimality tests solve thousands of benchmark problems; one build serves all.
cargo test --release --workspace --all-targets
cargo test --release --workspace --doc
