# FCBV-Net fitted on the annotator's transitions with and without stand-ins for hidden landmarks
# (configs/fcbv-cpu.yaml on data/cpu/oracle, + configs/fcbv-cpu-oracle-reach.yaml on
# data/cpu/oracle-reach; both collected and fitted in one GPU window), beside the zoo's v7,
# random actions and both annotators, on 60 unseen starts of the GPU simulator:
#   fcbv evaluate --config configs/eval/oracle-reach-gpu.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v7), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle-reach 1300, policy: fcbv, checkpoint: runs/fcbv-cpu-oracle-reach/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
  - {name: Oracle (landmark reach 0.10 m), policy: oracle, oracle: {landmark_reach: 0.10}}
conditions: [unseen]
trials: 60
max_actions: 8
seed: 1
batch_size: 30
workers: 1
device: cuda:0
model_device: cuda:0
out: runs/eval-oracle-reach-gpu
paired_with: [FCBV-Net oracle 1300, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
