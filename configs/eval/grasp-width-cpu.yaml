# How far apart the two grippers of a Fling or Drag must be (PolicyConfig.min_grasp_width), chosen
# on validation starts: seed 1, not the results table's seed 0, so the table is not tuned on its
# own trials. FCBV-Net after the oracle's re-labels (configs/fcbv-cpu-relabelled.yaml), the
# round-2 model (zoo fcbv-cpu) and Sim-SF on the oracle data, each at the default 0.15 m and wider.
#   fcbv evaluate --config configs/eval/grasp-width-cpu.yaml
methods:
  - {name: FCBV-Net + re-labels; 0.15 m, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net + re-labels; 0.30 m, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.30}}
  - {name: FCBV-Net + re-labels; 0.40 m, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net + self-supervised round; 0.30 m, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.30}}
  - {name: Sim-SF (CPU scale); 0.15 m, policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
  - {name: Sim-SF (CPU scale); 0.30 m, policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt, selection: {min_grasp_width: 0.30}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1              # validation starts: other garments' crumples than the table's seed 0
batch_size: 4
workers: 2
out: runs/eval-grasp-width-cpu
paired_with: [FCBV-Net + re-labels; 0.15 m, Sim-SF (CPU scale); 0.15 m]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
