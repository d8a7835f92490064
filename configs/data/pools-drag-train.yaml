# Drag-only deformation pool (train split) at paper scale: the first stage of the F_feat
# curriculum (docs/features.md). Self-play trajectories from flat whose random primitives are
# drags only, so the garment never flips and changes step by step; built like pools-train.yaml.
#   fcbv data pools --config configs/data/pools-drag-train.yaml --pools.device cuda:0 --pools.batch_size 128
out: data/pools-drag/train
split: train
states: 31             # paper: up to 31 states per instance
random_actions: 1      # our choice: one random primitive per state
crumpled: false
chain: true
actions:
  primitive_weights: [0.0, 1.0, 0.0, 0.0]   # fling, drag, pick_place, done: drags only (our choice)
batch_size: 8
seed: 0
device: cpu
