# Does FCBV-Net at CPU scale gain from more data? The recipe's network and epochs on the oracle's
# 1,300 transitions (configs/fcbv-cpu.yaml), on four times as many (configs/fcbv-cpu-x4.yaml),
# and on those plus a self-supervised round of 1,600 by the zoo's fcbv-cpu v6
# (configs/fcbv-cpu-x4-self-supervised.yaml), with the zoo's v6 as the bridge to the CPU-scale table,
# random actions and the oracle, all on identical seeded unseen starts.
# Seed 1 starts choose (validation); seed 0 starts, the CPU table's, test.
#   bash examples/data_scale.sh      (collects, fits, then runs this with --evaluate.seed 1 and 0)
methods:
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 + self-supervised 1600, policy: fcbv, checkpoint: runs/fcbv-cpu-x4-self-supervised/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-data-scale
paired_with: [FCBV-Net oracle 1300, FCBV-Net (zoo fcbv-cpu v6), Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
