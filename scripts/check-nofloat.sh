#!/usr/bin/env bash
# Builds psnn-core/nofloat-probe (the fixed path as a firmware uses it) for thumbv6m-none-eabi (Cortex-M0+,
# no FPU) and fails if the code references a soft-float routine. Prints the probe's code size.
set -euo pipefail
cd "$(dirname "$0")/../psnn-core/nofloat-probe"
cargo build --release --target thumbv6m-none-eabi --quiet
lib=target/thumbv6m-none-eabi/release/libpsnn_nofloat_probe.a
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$tmp" && ar x "$OLDPWD/$lib" $(ar t "$OLDPWD/$lib" | grep psnn_nofloat_probe))
undefined=$(arm-none-eabi-nm -u "$tmp"/*.o | awk '{print $2}' | sort -u)
echo "probe references: $(echo $undefined)"
arm-none-eabi-size "$tmp"/*.o | awk 'NR==2 {print "fixed-path code (decode + engine + MC), text bytes: " $1}'
if grep -E '^__aeabi_(f|d|i2f|ui2f|l2f|ul2f|i2d)|^__(add|sub|mul|div)(s|d)f3|^__(fix|float)' <<<"$undefined"; then
    echo "ERROR: the fixed path links floating-point routines" >&2
    exit 1
fi
