# Branching self-supervised data for the pair head (docs/training.md, "Counterfactual pairs"):
# the zoo's fcbv-cpu v7 acts on training garments, and from every state it acts in, 8 other
# actions of the primitive it chose (two random observed points at least 0.40 m apart for a
# Fling or Drag) are simulated from a copy of that state and recorded with what each gained.
# NN_Q then sees the outcomes of pairs it did not choose, from the same states.
#   fcbv collect --config configs/collect/cpu-branch.yaml   (a GPU: --device cuda:0 --model_device cuda:0)
out: data/cpu/branch
target: 4500           # our choice: about 500 states x (1 + 8) transitions
policy: model
checkpoint: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt
selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}   # as v7 acts (its zoo selection)
epsilon: 0.0           # our choice: the states v7 itself visits; the branches explore
branches: 8            # our choice
split: train
batch_size: 8
max_steps: 8           # as the evaluation's budget
seed: 21               # our choice: starts apart from the recipe's rounds
device: cpu
workers: 2
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
