# The CPU-scale table of the iterative recipe, in one run on the CPU table's 20 unseen starts
# (seed 0, configs/eval/cpu.yaml): FCBV-Net after the oracle's re-labels (round 3,
# configs/fcbv-cpu-relabelled.yaml) with the default grasp width and with 0.40 m, the width chosen
# on validation starts (configs/eval/grasp-width-cpu.yaml, seed 1); the round-2 model (zoo
# fcbv-cpu v4); Sim-SF on the oracle data at both widths and on oracle + round 2; UGM-PolicyTransfer,
# random actions and the oracle.
#   fcbv evaluate --config configs/eval/iterative-cpu.yaml
methods:
  - {name: FCBV-Net + re-labels, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net + re-labels; grasps >= 0.40 m, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net + self-supervised round, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
  - {name: Sim-SF (CPU scale); grasps >= 0.40 m, policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt, selection: {min_grasp_width: 0.40}}
  - {name: Sim-SF + self-supervised round, policy: sim_sf, checkpoint: runs/sim-sf-cpu-self-supervised/best.ckpt}
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-iterative-cpu
paired_with: [FCBV-Net + re-labels; grasps >= 0.40 m, Sim-SF (CPU scale), Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
