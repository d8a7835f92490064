# The CPU-scale results table (docs/results.md, docs/training.md):
#   fcbv evaluate --config configs/eval/cpu.yaml
# 20 trials per condition as the paper; at most 5 actions at CPU scale (our choice: FinalCovH5
# needs 5; the paper allows 8, so Steps80 here counts a never-reaching trial as 6). Unseen only
# at CPU scale (our choice, for time); configs/eval/paper.yaml runs both conditions.
methods:
  - {name: FCBV-Net (CPU scale), policy: fcbv, checkpoint: runs/fcbv-cpu/round2.ckpt, selection: {num_points: 1024}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/sim-sf.ckpt}   # configs/sim-sf-cpu.yaml
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 5
seed: 0
batch_size: 4
out: runs/eval-cpu
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
