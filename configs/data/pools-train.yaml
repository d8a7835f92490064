# Deformation Training Pool: up to 31 states per training garment (paper). On a GPU device the
# garments batch far better: `fcbv data pools --config configs/data/pools-train.yaml --pools.device cuda:0`
out: data/pools/train
split: train
states: 31             # paper: up to 31 states per instance
random_actions: 1      # our choice: one random primitive after each crumple
batch_size: 8
seed: 0
device: cpu
