# Does averaging the scores of several FCBV-Nets (docs/training.md, "Ensembles") beat its members?
# The three models of configs/eval/data-scale.yaml (FCBV-Net on the oracle's 1,300, on 5,200 and on
# 5,200 + a self-supervised round of 1,600), the first two and all three as ensembles, and the zoo's
# v6, on identical seeded unseen starts (seed 0: the CPU table's starts; on a CPU the members' rows
# are those of docs/results/data-scale-cpu/).
#   bash examples/data_scale.sh      (collects and fits the members; STAGES="data fit")
#   fcbv evaluate --config configs/eval/ensemble-data-scale.yaml
methods:
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 + self-supervised 1600, policy: fcbv, checkpoint: runs/fcbv-cpu-x4-self-supervised/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Ensemble of 1300 and 5200, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, ensemble: [runs/fcbv-cpu-x4/checkpoints/last.ckpt], selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Ensemble of all three, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, ensemble: [runs/fcbv-cpu-x4/checkpoints/last.ckpt, runs/fcbv-cpu-x4-self-supervised/checkpoints/last.ckpt], selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-ensemble-data-scale
paired_with: [Ensemble of all three, Ensemble of 1300 and 5200, FCBV-Net oracle 1300]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
