# CPU-scale round 2 of the iterative recipe (docs/training.md): the round-1 FCBV-Net (the
# 14-epoch model of the oracle data) collects self-supervised transitions, half of its actions
# replaced by random ones (exploration). Their rewards are what the model's own choices and
# random ones really gained, so NN_Q learns which pairs fail, which the oracle's data never shows.
out: data/cpu/self_supervised
target: 400            # our CPU-scale choice (paper: ~1,100 beside 200 annotated; ours beside 1,300)
policy: model
checkpoint: runs/fcbv-cpu-long/best.ckpt
selection: {num_points: 1024}   # as the model is evaluated: the clouds it was trained on
epsilon: 0.5           # our choice: half random actions, whose outcomes span every grasp width
split: train
batch_size: 4
max_steps: 8           # as the evaluation's budget
seed: 2
device: cpu
workers: 2             # our choice: both CPU cores; each worker loads the model
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
