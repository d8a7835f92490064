# Deformation Unseen-Instance Test Pool: the 49 held-out garments, never used in training; built
# like the training pool (configs/data/pools-train.yaml) with another seed.
out: data/pools/unseen
split: unseen
states: 31
random_actions: 1
crumpled: false
chain: true
batch_size: 8
seed: 1
device: cpu
