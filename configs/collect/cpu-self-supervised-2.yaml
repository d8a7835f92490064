# A second self-supervised round (our addition to the paper's recipe): the round-2 model
# (configs/fcbv-cpu-self-supervised.yaml, zoo fcbv-cpu) collects as round 2 did, on other starts.
out: data/cpu/self_supervised_2
target: 400            # our choice: as round 2
policy: model
checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt
selection: {num_points: 1024}   # as the model is evaluated: the clouds it was trained on
epsilon: 0.5           # our choice: as round 2
split: train
batch_size: 4
max_steps: 8           # as the evaluation's budget
seed: 4                # our choice: other starts than round 2 (seed 2)
device: cpu
workers: 2             # our choice: both CPU cores; each worker loads the model
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
