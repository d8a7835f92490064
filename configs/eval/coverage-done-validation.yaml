# Done from a coverage estimate, the threshold chosen on validation starts (seed 1; the CPU-scale
# table's starts, seed 0, are the test: configs/eval/coverage-done-cpu.yaml). The zoo's fcbv-cpu v6
# as shipped against the same network with a coverage head fitted onto it
# (configs/fcbv-cpu-coverage-probe.yaml: every other weight is v6's, so until it says Done it acts
# as v6 does), ending an episode where the head's estimate reaches 0.85, 0.90 or 0.95.
# Chosen here: 0.90, the highest mean end coverage of the three (0.883; 0.879 at 0.85, 0.877 at
# 0.95; docs/results/coverage-done-validation/diagnostics.md), the setting the zoo's fcbv-cpu v7 ships.
#   fcbv fit --config configs/fcbv-cpu.yaml --config configs/fcbv-cpu-coverage-probe.yaml
#   fcbv evaluate --config configs/eval/coverage-done-validation.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: v6 + coverage head (Done at 0.85), policy: fcbv, checkpoint: runs/fcbv-cpu-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.85}}
  - {name: v6 + coverage head (Done at 0.90), policy: fcbv, checkpoint: runs/fcbv-cpu-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: v6 + coverage head (Done at 0.95), policy: fcbv, checkpoint: runs/fcbv-cpu-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.95}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1
batch_size: 4
workers: 2
out: runs/eval-coverage-done-validation
paired_with: [FCBV-Net (zoo fcbv-cpu v6)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
