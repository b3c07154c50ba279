#!/usr/bin/env python3
"""Flash, RAM and per-timestep cost of the psnn firmware under QEMU.

Builds the three firmware variants (M4F f32, M4F fixed, M0 fixed) with the assets in ASSETS (default
`assets/`), reads their section sizes, runs each under qemu-system-arm with the instruction-count plugin
(`qemu-plugin/insn_count.c`), and prints one table. Instruction counts are exact and repeatable
(counted per executed guest instruction between the `psnn_mark_begin`/`psnn_mark_end` markers around
each window's replay). Time per step is an estimate: instructions × CPI / f, with CPI = 1.0 (single-cycle
ALU, zero-wait-state flash or ART cache) and a pessimistic CPI = 1.5 (flash wait states, load-use stalls)
at 168 MHz.

Usage: python3 footprint.py [ASSETS_DIR] [--markdown] [--profile[=N]]

With --profile the plugin also records how often each instruction ran inside the measured regions, and for each
build the script prints where they went: the N (default 25) costliest source lines (innermost inlined location,
from the ELF's debug info via addr2line) and the out-of-line functions (from nm), as shares of all measured
instructions of that build (both modes, every window).
"""
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
MHZ = 168.0
VARIANTS = [
    ("Cortex-M4F f32", "thumbv7em-none-eabihf", False, "model-f32.psnn", ["mps2-an386", "cortex-m4"]),
    ("Cortex-M4F fixed", "thumbv7em-none-eabihf", True, "model-fixed.psnn", ["mps2-an386", "cortex-m4"]),
    ("Cortex-M0 fixed", "thumbv6m-none-eabi", True, "model-fixed.psnn", ["microbit", "cortex-m0"]),
]


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def sections(elf):
    out = run(["arm-none-eabi-size", "-A", elf]).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith("."):
            sizes[parts[0]] = int(parts[1])
    return sizes


def symbol(elf, name):
    for line in run(["arm-none-eabi-nm", elf]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == name:
            return "0x" + parts[0]
    raise SystemExit(f"{elf}: no symbol {name}")


def profile(elf, hist, top):
    """Print the costliest source lines and functions of a PC histogram ("0xADDR COUNT" lines)."""
    counts = {}
    with open(hist) as f:
        for line in f:
            a, c = line.split()
            counts[int(a, 16)] = int(c)
    total = sum(counts.values()) or 1
    # Out-of-line functions: nm's sized text symbols.
    syms = []
    for line in run(["arm-none-eabi-nm", "-S", "--size-sort", "-C", elf]).stdout.splitlines():
        parts = line.split(maxsplit=3)
        if len(parts) == 4 and parts[2] in "tTwW":
            syms.append((int(parts[0], 16) & ~1, int(parts[1], 16), parts[3]))
    per_fn = {}
    for a, c in counts.items():
        name = next((n for s0, sz, n in syms if s0 <= a < s0 + sz), "?")
        per_fn[name] = per_fn.get(name, 0) + c
    # Innermost inlined source location per address.
    addrs = sorted(counts)
    out = run(["arm-none-eabi-addr2line", "-e", elf, "-i", "-f", "-C", "-a"] + [hex(a) for a in addrs]).stdout
    loc, cur, lines = {}, None, []
    for line in out.splitlines() + ["0x0"]:
        if line.startswith("0x"):
            if cur is not None and len(lines) >= 2:
                # (function, file:line) pairs, innermost first.
                loc[cur] = f"{lines[1].split(' (discriminator')[0]} {lines[0][:60]}"
            cur, lines = int(line, 16), []
        else:
            lines.append(line)
    per_line = {}
    for a, c in counts.items():
        k = loc.get(a, "?")
        k = k.split("/src/", 1)[-1] if "/src/" in k else k
        per_line[k] = per_line.get(k, 0) + c
    print(f"  {total:,} instructions in the measured regions")
    print("  by function (out of line):")
    for n, c in sorted(per_fn.items(), key=lambda x: -x[1])[:top]:
        print(f"    {100*c/total:5.1f} %  {c:>11,}  {n}")
    print("  by source line (innermost inlined location):")
    for n, c in sorted(per_line.items(), key=lambda x: -x[1])[:top]:
        print(f"    {100*c/total:5.1f} %  {c:>11,}  {n}")


def main():
    prof = [a for a in sys.argv[1:] if a.startswith("--profile")]
    top = int(prof[0].split("=", 1)[1]) if prof and "=" in prof[0] else 25
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    assets = os.path.abspath(args[0] if args else os.path.join(HERE, "assets"))
    plugin = os.path.join(HERE, "target", "libinsn_count.so")
    os.makedirs(os.path.dirname(plugin), exist_ok=True)
    run(["gcc", "-shared", "-fPIC", "-O2", "-o", plugin, os.path.join(HERE, "qemu-plugin", "insn_count.c")])
    env = dict(os.environ, PSNN_FW_ASSETS=assets)
    env.pop("RUSTFLAGS", None)
    vec_bytes = os.path.getsize(os.path.join(assets, "samples.bin"))
    rows = []
    for name, target, fixed, model_file, machine in VARIANTS:
        cmd = ["cargo", "build", "--release", "--target", target] + (["--features", "fixed"] if fixed else [])
        run(cmd, cwd=HERE, env=env)
        elf = os.path.join(HERE, "target", target, "release", "psnn-firmware")
        s = sections(elf)
        model_bytes = os.path.getsize(os.path.join(assets, model_file))
        flash = s.get(".vector_table", 0) + s.get(".text", 0) + s.get(".rodata", 0) + s.get(".data", 0)
        ram_static = s.get(".data", 0) + s.get(".bss", 0) + s.get(".uninit", 0)
        b, e = symbol(elf, "psnn_mark_begin"), symbol(elf, "psnn_mark_end")
        qemu = ["timeout", "600", "qemu-system-arm", "-machine", machine[0], "-cpu", machine[1], "-nographic",
                "-monitor", "none", "-semihosting-config", "enable=on,target=native",
                "-plugin", f"{plugin},begin={b},end={e}" + (f",hist={elf}.hist" if prof else ""),
                "-d", "plugin", "-kernel", elf]
        p = subprocess.run(qemu, capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(f"{name}: firmware failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
        text = p.stdout + p.stderr
        wins = re.findall(r"^W (\d+) ([SD]) task \d+ label \d+ steps (\d+) in (\d+) pred \d+ h (\d+) (\d+)", text, re.M)
        regions = [int(x) for x in re.findall(r"^insn_count region \d+ insns (\d+)", text, re.M)]
        if len(regions) != len(wins):
            raise SystemExit(f"{name}: {len(regions)} regions for {len(wins)} windows")
        stack = int(re.search(r"stack peak (\d+) bytes", text).group(1))
        state = int(re.search(r"engine state (\d+) bytes", text).group(1))
        per = []
        for (i, mode, steps, n_in, h1, h2), insns in zip(wins, regions):
            steps = int(steps)
            per.append((mode, int(n_in) / (steps * 156.0), (int(h1) + int(h2)) / (steps * 256.0), insns / steps))
        rows.append((name, flash, model_bytes, vec_bytes, ram_static, stack, state, per))
        if prof:
            print(f"{name}: where the instructions go")
            profile(elf, f"{elf}.hist", top)

    md = "--markdown" in sys.argv
    shown = os.path.relpath(assets, os.path.dirname(HERE)) if assets.startswith(os.path.dirname(HERE)) else assets
    print(f"assets: {shown} (`python3 firmware/footprint.py`)")
    print()
    print("| build | flash total | model | test windows | code + consts | static RAM | peak stack | engine state |")
    print("|---|---|---|---|---|---|---|---|")
    for name, flash, model, vec, ram, stack, state, _ in rows:
        code = flash - model - vec
        print(f"| {name} | {flash/1024:.1f} KiB | {model/1024:.1f} KiB | {vec/1024:.1f} KiB | {code/1024:.1f} KiB "
              f"| {ram} B | {stack} B | {state} B |")
    print()
    print(f"Per-timestep cost (exact instruction counts under QEMU; µs at {MHZ:.0f} MHz for CPI 1.0 – 1.5):")
    print()
    print("| build | mode | input density | hidden density | instructions / step | µs / step |")
    print("|---|---|---|---|---|---|")
    for name, *_rest, per in rows:
        for mode, din, dh, ips in per:
            us = ips / MHZ
            print(f"| {name} | {'stochastic' if mode == 'S' else 'deterministic'} | {100*din:.1f} % | {100*dh:.1f} % "
                  f"| {ips:,.0f} | {us:.1f} – {1.5*us:.1f} |")
    _ = md


if __name__ == "__main__":
    main()
