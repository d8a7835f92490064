# CPU-scale round 2 of the iterative recipe (docs/training.md): the round-1 FCBV-Net collects
# self-supervised transitions, half of its actions replaced by random ones (exploration).
out: data/cpu/self_supervised
target: 40             # our CPU-scale choice (paper: ~1,100)
policy: model
checkpoint: runs/fcbv-cpu/round1.ckpt
epsilon: 0.5           # our choice: the oracle's re-labels then correct real mistakes
split: train
batch_size: 4
max_steps: 4
seed: 2
device: cpu
workers: 2             # our choice: both CPU cores; each worker loads the model
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
