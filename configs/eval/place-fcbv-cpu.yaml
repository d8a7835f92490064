methods:
  - {name: FCBV-Net (CPU scale), policy: fcbv, checkpoint: runs/fcbv-cpu/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net place mirrored, policy: fcbv, checkpoint: runs/fcbv-cpu/best.ckpt, selection: {num_points: 1024, place: mirror}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
out: runs/eval-place-fcbv
paired_with: [Random, FCBV-Net (CPU scale)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
