# FCBV-Net fitted on the same 1,300 annotator transitions (configs/fcbv-cpu.yaml) with three frozen
# F_feats: the shipped drag-only one, it pre-trained further on the full-mix pool, and the same with
# the canonical-coordinate term (configs/fcbv-cpu-f-feat-{full-mix,canonical}.yaml), beside the zoo's
# v7 and random actions, on 60 unseen starts of the GPU simulator (those of
# configs/eval/oracle-reach-gpu.yaml):
#   fcbv evaluate --config configs/eval/f-feat-canonical-gpu.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v7), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: F_feat drag-only, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: F_feat full mix, policy: fcbv, checkpoint: runs/fcbv-cpu-f-feat-full-mix/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: F_feat full mix + L_can, policy: fcbv, checkpoint: runs/fcbv-cpu-f-feat-canonical/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 60
max_actions: 8
seed: 1
batch_size: 30
workers: 1
device: cuda:0
model_device: cuda:0
out: runs/eval-f-feat-canonical-gpu
paired_with: [F_feat drag-only, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
