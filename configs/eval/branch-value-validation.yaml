# NN_Q refitted on branching data against the zoo's fcbv-cpu v7 on the CPU-scale validation starts (seed 1: 20 unseen starts apart from the table's): the same
# networks but the pair head (configs/fcbv-cpu-branch-value.yaml), the same selection, beside
# random actions:
#   fcbv evaluate --config configs/eval/branch-value-validation.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v7), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/7/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: v7 + NN_Q from branching data, policy: fcbv, checkpoint: runs/fcbv-cpu-branch-value/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, done_at_coverage: 0.90}}
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1
batch_size: 4
workers: 2
out: runs/eval-branch-value-validation
paired_with: [FCBV-Net (zoo fcbv-cpu v7), Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
