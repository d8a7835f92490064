# Does a Done learned from coverage end the episodes higher? FCBV-Net at CPU scale on the oracle's
# 1,300 transitions (configs/fcbv-cpu.yaml) against the same fit with every annotated label of a
# state at or above 0.85 coverage taken as Done (configs/fcbv-cpu-done.yaml), one factor changed,
# with the zoo's v6 as the bridge to the CPU-scale table and random actions, on identical seeded
# unseen starts. diagnostics.md's "Done at the threshold" table has the end-of-episode coverage.
# Seed 1 starts are validation; seed 0 starts, the CPU table's, test.
#   fcbv evaluate --config configs/eval/done-cpu.yaml [--evaluate.seed 1 --evaluate.out runs/eval-done-cpu-validation]
methods:
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 Done at 0.85, policy: fcbv, checkpoint: runs/fcbv-cpu-done/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-done-cpu
paired_with: [FCBV-Net oracle 1300, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
