# CPU-scale drag-only deformation pool (train split): the first stage of the F_feat curriculum
# (docs/features.md). Self-play trajectories from flat whose random primitives are drags only,
# so states never flip and change step by step. Our choice: 72 garments x 8 states.
out: data/pools-cpu-drag/train
split: train
garments: 72
states: 8
random_actions: 1
crumpled: false
chain: true
actions:
  primitive_weights: [0.0, 1.0, 0.0, 0.0]   # fling, drag, pick_place, done: drags only
batch_size: 8
seed: 0
device: cpu
sim:
  garments:
    edge_length: 0.025   # as configs/sim/demo.yaml
