#!/usr/bin/env bash
# The project's one test command (README): lints, host tests, no_std cross builds, the 32-bit ARM
# and big-endian PowerPC cross tests under qemu-user, and a lint of the host crates for 32-bit ARM.
# Toolchain setup: scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"

echo "== setup (installs only what is missing)"
bash scripts/setup.sh

# The Fig. 3 drawing test must not skip for want of a font (setup installs one).
export PSNN_REQUIRE_FONT=1

echo "== fmt"
cargo fmt --all -- --check
echo "== clippy"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy -p psnn-core --all-targets --features fast-math -- -D warnings
echo "== host tests"
cargo test --workspace
cargo test -p psnn-core --features fast-math

echo "== fuzzing, bounded (fuzz/README.md; the long run is documented there)"
cargo run -q -p psnn-fuzz --profile fuzz -- all --seconds 5

echo "== no_std builds (the sysroots have no std: building is the proof)"
cargo build -p psnn-core --target thumbv7em-none-eabihf
cargo build -p psnn-core --target thumbv6m-none-eabi
bash scripts/check-nofloat.sh

echo "== 32-bit ARM cross test under qemu-user"
export CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_LINKER=arm-linux-gnueabihf-gcc
export CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUNNER="qemu-arm -L /usr/arm-linux-gnueabihf"
cargo test -p psnn-core --target armv7-unknown-linux-gnueabihf

echo "== the host crates on a CPU without x86 vector units (their x86 kernels have portable paths)"
cargo clippy -p psnn-cli --target armv7-unknown-linux-gnueabihf -- -D warnings

echo "== big-endian PowerPC cross test under qemu-user (the model format is explicitly little-endian)"
export CARGO_TARGET_POWERPC_UNKNOWN_LINUX_GNU_LINKER=powerpc-linux-gnu-gcc
export CARGO_TARGET_POWERPC_UNKNOWN_LINUX_GNU_RUNNER="qemu-ppc -L /usr/powerpc-linux-gnu"
cargo test -p psnn-core --target powerpc-unknown-linux-gnu

echo "== firmware under qemu-system-arm: bit-identical to host psnn-core (M4F f32, M4F fixed, M0 fixed)"
(cd firmware && cargo fmt -- --check)
(cd firmware && env -u RUSTFLAGS cargo clippy --release -- -D warnings)
(cd firmware && env -u RUSTFLAGS cargo clippy --release --target thumbv6m-none-eabi -- -D warnings)
# `--workspace`, as in the host tests above, so that their build can be reused.
cargo test --workspace --test firmware_qemu -- --ignored

# The criterion benches (tests/benches/core.rs, trainer.rs) are type-checked by clippy --all-targets
# above; run them with: cargo bench -p psnn-tests --bench core (or --bench trainer)
echo "all checks passed"
