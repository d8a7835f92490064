# CPU-scale drag-only deformation pool of 8 unseen garments x 8 states, for `fcbv features eval`
# of the curriculum's first stage (docs/features.md); built like pools-cpu-drag-train.yaml.
out: data/pools-cpu-drag/unseen
split: unseen
garments: 8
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
