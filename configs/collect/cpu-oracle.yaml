# The CPU-scale recipe's training data (examples/recipe_cpu.sh, docs/training.md): oracle transitions at the demo's
# resolution with 2,048 points.
# Paper scale is configs/collect/oracle.yaml (200 transitions, 10,000 points).
out: data/cpu/oracle
target: 1300           # paper: 1,300 actions (its 200 annotated + 1,100 collected); the oracle's cost nothing but simulation
policy: oracle
split: train
batch_size: 4
max_steps: 8           # as the evaluation's budget, so late states (Drag, PickPlace, Done) are labelled too
seed: 0
device: cpu
workers: 2             # our choice: both CPU cores (docs/data.md, workers)
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
