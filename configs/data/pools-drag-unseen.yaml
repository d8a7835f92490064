# Drag-only deformation pool of the 49 unseen garments, for `fcbv features eval` of the
# curriculum's first stage (docs/features.md); built like pools-drag-train.yaml with another seed.
out: data/pools-drag/unseen
split: unseen
states: 31
random_actions: 1
crumpled: false
chain: true
actions:
  primitive_weights: [0.0, 1.0, 0.0, 0.0]   # fling, drag, pick_place, done: drags only (our choice)
batch_size: 8
seed: 1
device: cpu
