# CPU-scale round 3 of the iterative recipe: oracle re-labels of a share of round 2's states.
source: data/cpu/self_supervised
out: data/cpu/relabelled
share: 0.64            # paper: 700 of ~1,100 (here 256 of 400 chosen)
limit: 112             # our CPU-scale choice: the first 112 chosen, the re-labels the zoo's fcbv-cpu v6 was trained on (each re-label replays its episode, slow on a CPU); null re-labels all 256
batch_size: 4
seed: 0
device: cpu
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
