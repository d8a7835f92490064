#!/usr/bin/env bash
# The iterative recipe end to end at CPU scale (docs/training.md), from an F_feat export:
#   oracle data -> train -> self-supervised collection with the model -> oracle re-labels -> retrain
#   -> the Sim-SF baseline on the same data -> the results table of every method
# Usage: bash examples/recipe_cpu.sh [F_FEAT]   (default runs/f_feat-cpu.pt)
set -euo pipefail
FEATURES=${1:-runs/f_feat-cpu.pt}
fcbv collect --config configs/collect/cpu-oracle.yaml
rm -rf runs/fcbv-cpu/checkpoints
fcbv fit --config configs/fcbv-cpu.yaml --model.init_args.features "$FEATURES"
cp runs/fcbv-cpu/checkpoints/last.ckpt runs/fcbv-cpu/round1.ckpt
fcbv collect --config configs/collect/cpu-self-supervised.yaml
fcbv data relabel --config configs/collect/cpu-relabel.yaml
rm -rf runs/fcbv-cpu/checkpoints
fcbv fit --config configs/fcbv-cpu.yaml --model.init_args.features "$FEATURES" \
  --data.init_args.roots "[data/cpu/oracle, data/cpu/self_supervised, data/cpu/relabelled]"
cp runs/fcbv-cpu/checkpoints/last.ckpt runs/fcbv-cpu/round2.ckpt
rm -rf runs/sim-sf-cpu/checkpoints
fcbv fit --config configs/sim-sf-cpu.yaml     # Sim-SF: images only, the same three folders as round 2
cp runs/sim-sf-cpu/checkpoints/last.ckpt runs/sim-sf-cpu/sim-sf.ckpt
fcbv evaluate --config configs/eval/cpu.yaml
