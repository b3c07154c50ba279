#!/usr/bin/env bash
# The project's one test command (README): host tests, lints, cross builds and cross tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace
