methods:
  - {name: FCBV-Net + self-supervised round, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net + self-supervised round; grasps >= 0.30 m, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.30}}
  - {name: FCBV-Net + self-supervised round; no PickPlace, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024, primitives: [fling, drag, done]}}
  - {name: FCBV-Net + self-supervised round; place mirror, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024, place: mirror}}
  - {name: FCBV-Net + re-labels; grasps >= 0.30 m, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.30}}
  - {name: FCBV-Net + re-labels; no PickPlace, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024, primitives: [fling, drag, done]}}
  - {name: Sim-SF + re-labels, policy: sim_sf, checkpoint: runs/sim-sf-cpu-relabelled/best.ckpt}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
workers: 1
out: runs/eval-sel
paired_with: [FCBV-Net + self-supervised round, Sim-SF + re-labels]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
