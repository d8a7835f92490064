# Deformation Unseen-Instance Test Pool: the 49 held-out garments, never used in training.
out: data/pools/unseen
split: unseen
states: 31
random_actions: 1
batch_size: 8
seed: 1
device: cpu
