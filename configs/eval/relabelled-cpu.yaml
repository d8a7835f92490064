# The iterative recipe at CPU scale in one run: FCBV-Net after round 2 (zoo fcbv-cpu), after the
# oracle's re-labels (round 3, configs/fcbv-cpu-relabelled.yaml) and after a second
# self-supervised round (configs/fcbv-cpu-self-play-2.yaml); Sim-SF on the oracle data and on
# round 3's transitions; UGM-PolicyTransfer, random actions and the oracle; on the CPU table's
# 20 unseen starts (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/relabelled-cpu.yaml
methods:
  - {name: FCBV-Net + self-supervised round, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net + re-labels, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net + second self-supervised round, policy: fcbv, checkpoint: runs/fcbv-cpu-self-play-2/best.ckpt, selection: {num_points: 1024}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
  - {name: Sim-SF + re-labels, policy: sim_sf, checkpoint: runs/sim-sf-cpu-relabelled/best.ckpt}
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-relabelled-cpu
paired_with: [FCBV-Net + self-supervised round, Sim-SF (CPU scale), Sim-SF + re-labels, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
