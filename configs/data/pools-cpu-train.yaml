# CPU-scale deformation pool (train split) for configs/pretrain-cpu.yaml: our choice of 24 garments x 8
# states at the demo's 2.5 cm resolution, so it builds on 2 CPU cores in minutes (the paper-scale
# pools are configs/data/pools-train.yaml).
out: data/pools-cpu-chain/train
split: train
garments: 24
states: 8              # paper: up to 31; fewer here to keep the CPU build short
random_actions: 1      # our choice: one random primitive per state
crumpled: false        # a self-play trajectory from the flat garment, as configs/data/pools-train.yaml
chain: true
batch_size: 8
seed: 0
device: cpu
sim:
  garments:
    edge_length: 0.025   # as configs/sim/demo.yaml
