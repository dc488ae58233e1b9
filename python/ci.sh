#!/usr/bin/env bash
# CI for the Python bindings (python/ is its own Cargo workspace, built by
# maturin): fmt and clippy, then as a new user would: a fresh venv, the
# README's one install command, the README's example; then pytest against
# the CLI (the workspace's release binary).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

cargo fmt --manifest-path python/Cargo.toml -- --check
cargo clippy --manifest-path python/Cargo.toml --release -- -D warnings
cargo build --release -q  # the CLI the tests compare against

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
. "$work/venv/bin/activate"
pip install -q --upgrade pip
# The README's install command, from the repository root.
pip install -q "./python[examples]"
# The README's example, in a scratch directory beside a copy of fixtures/.
cp -r fixtures "$work/"
(cd "$work" && python "$root/python/examples/quickstart.py")
test -s "$work/rate_error.png"

pip install -q pytest
(cd "$work" && ABINS_BIN="$root/target/release/abins" python -m pytest -q -p no:cacheprovider "$root/python/tests")
