# Round 2 of the iterative recipe (paper: ~1,100 self-supervised interactions). Until the
# FCBV-Net policy exists (issue 5) the epsilon-mixture of the oracle stands in for the model;
# then `policy: model` with its checkpoint takes its place.
#   1. fcbv collect --config configs/collect/oracle.yaml                    (200 annotated)
#   2. fcbv collect --config configs/collect/recipe-self-supervised.yaml    (1,100 self-supervised)
#   3. fcbv data relabel --config configs/collect/recipe-relabel.yaml       (700 oracle re-labels)
#   4. train on all three folders (GarmentDataModule roots), then repeat 2-4 with the new model
out: data/recipe/self_supervised
target: 1100           # paper: ~1,100 self-supervised interaction trajectories
policy: mixture
epsilon: 0.5           # our choice: half random actions, so the oracle's re-labels correct real mistakes
split: train
batch_size: 8
max_steps: 4
seed: 2
device: cpu
