# Deformation Training Pool: up to 31 states per training garment (paper). Each garment's states
# are one self-play trajectory from flat (our choice, as UniGarmentManip's deformation sequences):
# state k is state k - 1 after one random primitive, so the pre-trainer can pair near states first.
# On a GPU device the garments batch far better:
#   fcbv data pools --config configs/data/pools-train.yaml --pools.device cuda:0 --pools.batch_size 128
out: data/pools/train
split: train
states: 31             # paper: up to 31 states per instance
random_actions: 1      # our choice: one random primitive per state
crumpled: false        # trajectories start from the flat garment ...
chain: true            # ... and continue from the previous state
batch_size: 8
seed: 0
device: cpu
