# CPU-scale round 1 of the iterative recipe (docs/training.md): oracle transitions at the demo's
# resolution with 2,048 points, so that the whole recipe runs on 2 CPU cores in about an hour.
# Paper scale is configs/collect/oracle.yaml (200 transitions, 10,000 points).
out: data/cpu/oracle
target: 120            # our CPU-scale choice (paper: 200)
policy: oracle
split: train
batch_size: 4
max_steps: 4
seed: 0
device: cpu
workers: 2             # our choice: both CPU cores (docs/data.md, workers)
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
