# The paper-scale campaign's oracle transitions (scripts/paper_scale.sh, stage data): the paper's
# 1,300 actions at the paper's resolution (N = 10,000 points, the default garments), on a GPU:
#   fcbv collect --config configs/collect/paper-oracle.yaml --collect.device cuda:0
# As configs/collect/cpu-oracle.yaml at CPU scale; configs/collect/oracle.yaml is the 200 that start
# the older mixture recipe.
out: data/paper/oracle
target: 1300           # paper: 1,300 actions (its 200 annotated + 1,100 collected); the oracle's cost nothing but simulation
policy: oracle
split: train
batch_size: 64         # our choice: one H100 batch (docs/benchmarks.md: 416 oracle transitions/min at 64)
max_steps: 8           # as the evaluation's budget, so late states (Drag, PickPlace, Done) are labelled too
seed: 0
device: cpu            # scripts/paper_scale.sh passes --collect.device (cuda:0 on a GPU)
