# The first CPU-scale table, every model trained on the oracle's 1,300 transitions alone
# (docs/results.md "Round 1: the oracle's transitions", docs/training.md), the eval stage of
# examples/recipe_cpu.sh:
#   fcbv evaluate --config configs/eval/oracle-data-cpu.yaml
# 20 trials and at most 8 actions per trial, as the paper; unseen garments only at CPU scale (our
# choice, for time; configs/eval/paper.yaml runs both conditions). Every method runs the same
# seeded starts; the two FCBV-Net ablations measure what F_feat is worth at equal data.
methods:
  - {name: FCBV-Net (CPU scale), policy: fcbv, checkpoint: runs/fcbv-cpu/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-long/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net random-init F_feat, policy: fcbv, checkpoint: runs/fcbv-cpu-random/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net xyz only, policy: fcbv, checkpoint: runs/fcbv-cpu-xyz/best.ckpt, selection: {num_points: 1024}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}   # configs/sim-sf-cpu.yaml
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2          # our choice: methods side by side, one per core of a 2-core CPU (results as one process)
out: runs/eval-oracle-data-cpu
paired_with: [Random, Sim-SF (CPU scale)]   # the must-beat references, trial by trial
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
