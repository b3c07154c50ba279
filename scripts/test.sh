#!/usr/bin/env bash
# The project's one test command (README): lints, host tests, no_std cross builds, and the 32-bit ARM
# and big-endian PowerPC cross tests under qemu-user. Toolchain setup is in .ci/run (see embedded-recipe.md).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"

echo "== fmt"
cargo fmt --all -- --check
echo "== clippy"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy -p psnn-core --all-targets --features fast-math -- -D warnings
echo "== host tests"
cargo test --workspace
cargo test -p psnn-core --features fast-math

echo "== no_std builds (the sysroots have no std: building is the proof)"
cargo build -p psnn-core --target thumbv7em-none-eabihf
cargo build -p psnn-core --target thumbv6m-none-eabi
bash scripts/check-nofloat.sh

echo "== 32-bit ARM cross test under qemu-user"
export CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_LINKER=arm-linux-gnueabihf-gcc
export CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUNNER="qemu-arm -L /usr/arm-linux-gnueabihf"
cargo test -p psnn-core --target armv7-unknown-linux-gnueabihf

echo "== big-endian PowerPC cross test under qemu-user (the model format is explicitly little-endian)"
export CARGO_TARGET_POWERPC_UNKNOWN_LINUX_GNU_LINKER=powerpc-linux-gnu-gcc
export CARGO_TARGET_POWERPC_UNKNOWN_LINUX_GNU_RUNNER="qemu-ppc -L /usr/powerpc-linux-gnu"
cargo test -p psnn-core --target powerpc-unknown-linux-gnu

# The criterion bench (tests/benches/core.rs) is type-checked by clippy --all-targets above;
# run it with: cargo bench -p psnn-tests --bench core
echo "all checks passed"
