# FCBV-Net with centred coordinates beside F_feat in X_in (configs/fcbv-cpu-f-feat-xyz.yaml,
# 1,040 steps) against Sim-SF (configs/sim-sf-cpu.yaml, the CPU table's 910-step model), on the
# CPU table's 20 unseen starts (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/inputs-vs-sim-sf-cpu.yaml
methods:
  - {name: FCBV-Net F_feat + xyz, policy: fcbv, checkpoint: runs/fcbv-cpu-f-feat-xyz/best.ckpt, selection: {num_points: 1024}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-inputs-vs-sim-sf-cpu
paired_with: [Sim-SF (CPU scale)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
