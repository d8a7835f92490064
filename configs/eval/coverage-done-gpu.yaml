# configs/eval/coverage-done-validation.yaml with more trials where a GPU is lent: the same
# methods beside random actions and the oracle, 60 trials a set (the GPU simulator's own seeded
# starts, identical for every method within a run; not the CPU's):
#   fcbv evaluate --config configs/eval/coverage-done-gpu.yaml --evaluate.seed 1   (then --evaluate.seed 2 --evaluate.out ...)
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: v6 + coverage head (Done at 0.85), policy: fcbv, checkpoint: runs/fcbv-cpu-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.85}}
  - {name: v6 + coverage head (Done at 0.90), policy: fcbv, checkpoint: runs/fcbv-cpu-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: v6 + coverage head (Done at 0.95), policy: fcbv, checkpoint: runs/fcbv-cpu-coverage-probe/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.95}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 60
max_actions: 8
seed: 1
batch_size: 30
workers: 1
device: cuda:0
model_device: cuda:0
out: runs/eval-coverage-done-gpu-seed1
paired_with: [FCBV-Net (zoo fcbv-cpu v6), Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
