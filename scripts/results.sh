#!/usr/bin/env bash
# Recompute every result the README publishes, into results/ (the benchmark command; not part of
# the test command). Finished runs are cached in results/cache/, so an interrupted run resumes and
# the quick protocol reuses the paper protocol's runs of seeds 1 and 2.
#
#   bash scripts/results.sh            # everything below, in this order
#   bash scripts/results.sh paper      # one part: paper | quick | shift | variants
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p psnn-cli
cli=target/release/psnn-cli
part="${1:-all}"

run() { echo "+ psnn-cli $*" >&2; "$cli" "$@"; }

if [[ $part == all || $part == paper ]]; then
    # Table II and Fig. 3: every method, the paper's 10 seeds x 50 epochs, built-in generator.
    run eval --protocol paper --out results
fi
if [[ $part == all || $part == quick ]]; then
    # The README's first command: seeds 1, 2 of the paper protocol.
    run eval --out results
fi
if [[ $part == all || $part == shift ]]; then
    # Data the recipe was not tuned on: generator seed 1, difficulty 1.3, 3 seeds.
    run eval --protocol paper --seeds 0..3 --data-seed 1 --difficulty 1.3 --out results \
        --methods psnn-vcl,ann-ewc,ann-lwf \
        --json results/eval-data1-diff1.3.json --figure results/fig-data1-diff1.3
    run eval --protocol paper --seeds 0..3 --data-seed 1 --difficulty 1.3 --out results \
        --methods psnn-jt --json results/eval-data1-diff1.3-psnn-jt.json \
        --figure results/fig-data1-diff1.3-psnn-jt
fi
if [[ $part == all || $part == variants ]]; then
    # Generator variants (psnn_data::synthetic::variant): does every method learn every task?
    for v in slip-onset slip-pattern timing; do
        run eval --protocol paper --seeds 0..3 --variant "$v" --out results \
            --methods psnn-naive,psnn-jt \
            --json "results/eval-variant-$v.json" --figure "results/fig-variant-$v"
        run eval --protocol paper --seeds 0..3 --variant "$v" --out results \
            --methods psnn-vcl \
            --json "results/eval-variant-$v-psnn-vcl.json" --figure "results/fig-variant-$v-psnn-vcl"
        run eval --protocol paper --seeds 0..3 --variant "$v" --out results \
            --methods ann-jt \
            --json "results/eval-variant-$v-ann-jt.json" --figure "results/fig-variant-$v-ann-jt"
    done
fi
