#!/usr/bin/env bash
# The project's test command: every Rust test (unit, integration, doc), a short run of each fuzz
# target, and every Python test. Nothing is installed globally: Python packages go into a virtual
# environment under target/ (target/py-venv), and cargo-fuzz, if missing, is installed with a message.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -d ../shared/data/movingai ]; then
  echo "error: ../shared/data (the benchmark maps) must sit beside this checkout" >&2
  exit 1
fi

# Rust: release, because the optimality tests solve thousands of benchmark problems. The default
# members exclude the Python bindings, so this needs no Python. The wheel below reuses this build.
cargo test --release --all-targets
cargo test --release --doc

# Fuzzing: a short run of each target (long runs: see README, "Reliability").
if ! command -v cargo-fuzz >/dev/null 2>&1; then
  echo "test.sh: cargo-fuzz is missing; installing it with 'cargo install cargo-fuzz --locked' (once, a few minutes)"
  cargo install cargo-fuzz --locked --quiet
fi
for target in loaders planner formation; do
  last=$(cargo fuzz run -s none --release "$target" -- -max_total_time=10 -print_final_stats=0 2>&1 | tail -n 1)
  echo "fuzz $target: $last"
done

# Python: a virtual environment under target/, the wheel (abi3, release, sharing target/ with the
# tests above) installed into it with its test and dask extras, then python/tests.
venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
  echo "test.sh: creating the virtual environment $venv"
  python3 -m venv "$venv"
fi
py="$PWD/$venv/bin/python"
"$py" -m pip install --quiet --disable-pip-version-check "maturin>=1.5,<2"
rm -f target/wheels/formation-*.whl
"$py" -m maturin build --release --quiet --out target/wheels
wheel=$(ls target/wheels/formation-*.whl)
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall "$wheel[test,dask]"
# Run from outside the source tree so the installed package (with its native module) is tested.
(cd python/tests && "$py" -m pytest -q -p no:cacheprovider .)
