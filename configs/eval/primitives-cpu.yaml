# What FCBV-Net's PickPlaces cost: the shipped CPU-scale model as it is and without PickPlace
# (PolicyConfig.primitives: the most likely allowed primitive is taken). Identical seeded starts;
# paired against the model as it is.
#   fcbv evaluate --config configs/eval/primitives-cpu.yaml
methods:
  - {name: FCBV-Net 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-long/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net without PickPlace, policy: fcbv, checkpoint: runs/fcbv-cpu-long/best.ckpt, selection: {num_points: 1024, primitives: [fling, drag, done]}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-primitives-cpu
paired_with: [FCBV-Net 14 epochs]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
