# Is the gain of more data larger than the spread of training? FCBV-Net on the oracle's 1,300 and
# on 5,200 (configs/fcbv-cpu.yaml, + fcbv-cpu-x4.yaml), three seeds each (+ fcbv-cpu-seed<k>.yaml,
# fcbv-cpu-x4-seed<k>.yaml), every model 8 epochs and its last checkpoint, beside the zoo's v6,
# random actions and the oracle, on identical seeded unseen starts; and the three seeds of each size as
# one ensemble (their scores averaged, docs/training.md "Ensembles"): is what one training run's noise
# adds to the values a factor?
#   SEEDS="1 2" SELF_SUPERVISED=0 EVAL_CONFIG=configs/eval/data-scale-seeds.yaml bash examples/data_scale.sh
methods:
  - {name: FCBV-Net oracle 1300 seed 0, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 seed 1, policy: fcbv, checkpoint: runs/fcbv-cpu-s1/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 seed 2, policy: fcbv, checkpoint: runs/fcbv-cpu-s2/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 seed 0, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 seed 1, policy: fcbv, checkpoint: runs/fcbv-cpu-x4-s1/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 seed 2, policy: fcbv, checkpoint: runs/fcbv-cpu-x4-s2/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 ensemble of seeds 0-2, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, ensemble: [runs/fcbv-cpu-s1/checkpoints/last.ckpt, runs/fcbv-cpu-s2/checkpoints/last.ckpt], selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 ensemble of seeds 0-2, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, ensemble: [runs/fcbv-cpu-x4-s1/checkpoints/last.ckpt, runs/fcbv-cpu-x4-s2/checkpoints/last.ckpt], selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-data-scale-seeds
paired_with: [FCBV-Net oracle 1300 seed 0, FCBV-Net oracle 5200 seed 0, FCBV-Net oracle 1300 ensemble of seeds 0-2, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
