# The step after configs/eval/data-scale.yaml: FCBV-Net on 1,300, 5,200 and 10,400 oracle
# transitions (configs/fcbv-cpu.yaml, + fcbv-cpu-x4.yaml, + fcbv-cpu-x8.yaml), Sim-SF on the same
# 5,200 (configs/sim-sf-cpu.yaml + sim-sf-cpu-x4.yaml), the zoo's v6 as the bridge to the CPU-scale
# table, random actions and the oracle, all on identical seeded unseen starts; every model 8
# epochs, its last checkpoint.
#   X8=1 bash examples/data_scale.sh      (collects, fits, then runs this with --evaluate.seed 1 and 0)
methods:
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 10400, policy: fcbv, checkpoint: runs/fcbv-cpu-x8/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Sim-SF oracle 5200, policy: sim_sf, checkpoint: runs/sim-sf-cpu-x4/checkpoints/last.ckpt}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-data-scale-x8
paired_with: [FCBV-Net oracle 5200, Sim-SF oracle 5200, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
