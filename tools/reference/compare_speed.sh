#!/usr/bin/env bash
# Time psnn against an independent PyTorch implementation on the same data, the same protocol and the same
# thread count, back to back and alternating (psnn, PyTorch, psnn, PyTorch, ...), so that every ratio compares
# two runs made within minutes of each other.
#
#   tools/reference/compare_speed.sh [--method si] [--epochs 10] [--threads 1] [--pairs 3] [--seed 0]
#                                    [--data DIR] [--psnn BIN] [--python BIN] [--out FILE]
#
# --method: an ANN baseline (naive, ewc, si or jt: psnn runs ann-METHOD, PyTorch torch_baselines.py) or a
# PSNN (psnn-naive or psnn-vcl: psnn runs that method, PyTorch torch_psnn.py). Times are training time
# only on both sides: psnn-cli bench's "total training time" and the sum of the script's train_secs
# (neither includes loading the data or evaluating; the ANN script's train_secs leave out EWC's Fisher,
# psnn's include it, so EWC is not a like-for-like comparison). --threads sets RAYON_NUM_THREADS for psnn
# and --threads for PyTorch. Without --data the built-in benchmark (generator seed 0) is written once to a
# temporary folder by psnn-cli gen-data; both sides read that folder. Prints one line per pair, the median
# ratio (PyTorch time / psnn time: above 1 means psnn is faster) and the load average before and after.
# Needs a Python with torch and numpy: --python BIN (default: python3 on PATH). On Debian 12,
# `apt-get install python3-torch libopenblas0-pthread` gives /usr/bin/python3 a CPU build of torch 1.13;
# that build calls the system BLAS, so install OpenBLAS with it (the reference BLAS slows PyTorch down).
set -euo pipefail

method=si epochs=10 threads=1 pairs=3 seed=0 data="" out="" python=python3
here="$(cd "$(dirname "$0")" && pwd)"
psnn="$here/../../target/release/psnn-cli"
while [ $# -gt 0 ]; do
  case "$1" in
    --method) method="$2"; shift 2 ;;
    --epochs) epochs="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --pairs) pairs="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --data) data="$2"; shift 2 ;;
    --psnn) psnn="$2"; shift 2 ;;
    --python) python="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1" >&2; exit 2 ;;
  esac
done
case "$method" in
  naive|ewc|si|jt) psnn_method="ann-$method" torch_script="torch_baselines.py" ;;
  psnn-naive|psnn-vcl) psnn_method="$method" torch_script="torch_psnn.py" ;;
  *) echo "--method must be naive, ewc, si, jt, psnn-naive or psnn-vcl" >&2; exit 2 ;;
esac
[ -x "$psnn" ] || { echo "no psnn-cli at $psnn (cargo build --release -p psnn-cli, or --psnn BIN)" >&2; exit 2; }
"$python" -c "import torch, numpy" 2>/dev/null || { echo "$python needs torch and numpy (--python BIN)" >&2; exit 2; }

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
if [ -z "$data" ]; then
  data="$tmp/data"
  "$psnn" gen-data --out "$data" --data-seed 0 >/dev/null
fi

run_psnn() {
  RAYON_NUM_THREADS="$threads" "$psnn" bench --method "$psnn_method" --epochs "$epochs" --seed "$seed" \
    --data "$data" >"$tmp/psnn.txt"
  sed -n 's/^total training time \([0-9.]*\) s$/\1/p' "$tmp/psnn.txt"
}
run_torch() {
  "$python" "$here/$torch_script" --data "$data" --methods "$method" --seeds "$seed" \
    --epochs "$epochs" --threads "$threads" >"$tmp/torch.txt"
  python3 -c 'import json, sys; print(round(sum(json.loads(open(sys.argv[1]).readline())["train_secs"]), 2))' \
    "$tmp/torch.txt"
}

echo "method $method, $epochs epochs per task, seed $seed, $threads thread(s), data $data"
echo "psnn: $psnn; torch $("$python" -c 'import torch; c = getattr(getattr(torch.backends, "cpu", None), "get_cpu_capability", None); print(torch.__version__, c() if c else "")')"
echo "before: $(uptime)"
ratios=()
for i in $(seq 1 "$pairs"); do
  p="$(run_psnn)"
  t="$(run_torch)"
  r="$(python3 -c "print(f'{$t / $p:.3f}')")"
  ratios+=("$r")
  line="pair $i: psnn $p s, PyTorch $t s, PyTorch / psnn $r"
  echo "$line"
  [ -z "$out" ] || echo "$method threads=$threads epochs=$epochs $line" >>"$out"
done
echo "after: $(uptime)"
median="$(printf '%s\n' "${ratios[@]}" | sort -g | python3 -c 'import sys; v=[float(x) for x in sys.stdin]; n=len(v); print(f"{(v[n//2] if n % 2 else (v[n//2-1]+v[n//2])/2):.3f}")')"
echo "median PyTorch / psnn over $pairs pairs: $median (above 1: psnn faster)"
