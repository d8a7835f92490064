# Round 3 of the iterative recipe: the oracle re-labels 700 of the ~1,100 self-supervised states
# (paper: 700 states re-annotated by experts to provide corrective actions).
source: data/recipe/self_supervised
out: data/recipe/relabelled
share: 0.64            # paper: 700 / 1,100
batch_size: 8
seed: 0
device: cpu
