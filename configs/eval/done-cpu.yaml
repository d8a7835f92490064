# Does a Done learned from coverage end the episodes higher? FCBV-Net at CPU scale on the oracle's
# 1,300 transitions (configs/fcbv-cpu.yaml) against the same fit with every annotated label of a
# state at or above 0.85 coverage taken as Done (configs/fcbv-cpu-done.yaml), one factor changed,
# each fitted with two seeds (configs/fcbv-cpu-seed1.yaml, configs/fcbv-cpu-done-seed1.yaml: the
# spread of one training beside the factor), with the zoo's v6 as the bridge to the CPU-scale table
# and random actions, on identical seeded unseen starts. diagnostics.md's "Done at the threshold" table has the end-of-episode coverage.
# Seed 1 starts are validation; seed 0 starts, the CPU table's, test.
#   bash examples/done_cpu.sh   (every stage below, resumably)
#   fcbv collect --config configs/collect/cpu-oracle.yaml
#   fcbv fit --config configs/fcbv-cpu.yaml [--config configs/fcbv-cpu-seed1.yaml]
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-done.yaml   (and configs/fcbv-cpu-done-seed1.yaml)
#   fcbv evaluate --config configs/eval/done-cpu.yaml
methods:
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 Done at 0.85, policy: fcbv, checkpoint: runs/fcbv-cpu-done/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 seed 1, policy: fcbv, checkpoint: runs/fcbv-cpu-s1/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 Done at 0.85 seed 1, policy: fcbv, checkpoint: runs/fcbv-cpu-done-s1/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-done-cpu
paired_with: [FCBV-Net oracle 1300, FCBV-Net oracle 1300 seed 1, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
