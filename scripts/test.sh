#!/usr/bin/env bash
# The project's test command: every Rust test (unit, integration, doc) and every Python test.
# It installs what it needs itself (Python packages from PyPI, the wheel it builds).
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -d ../shared/data/movingai ]; then
  echo "error: ../shared/data (the benchmark maps) must sit beside this checkout" >&2
  exit 1
fi

# Rust: release, because the optimality tests solve thousands of benchmark problems. The default
# members exclude the Python bindings, so this needs no Python.
cargo test --release --all-targets
cargo test --release --doc

# Fuzzing: a short run of each target (long runs: see README, "Reliability").
command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz --locked --quiet
for target in loaders planner formation; do
  cargo fuzz run -s none --release "$target" -- -max_total_time=10 -print_final_stats=0 2>&1 | tail -n 1
done

# Python: build the wheel (abi3, release, sharing target/ with the tests above), install it with
# the test dependencies, run python/tests.
python3 -m pip install --quiet --disable-pip-version-check "maturin>=1.5,<2" numpy pytest hypothesis mypy matplotlib pillow
rm -f target/wheels/formation-*.whl
python3 -m maturin build --release --quiet --out target/wheels
python3 -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/formation-*.whl
# Run from outside the source tree so the installed package (with its native module) is tested.
(cd python/tests && python3 -m pytest -q -p no:cacheprovider .)
