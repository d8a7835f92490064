# The selection of configs/eval/max-width-v6-validation.yaml on the CPU-scale table's starts
# (seed 0; configs/eval/cpu.yaml): the zoo's fcbv-cpu v6 as shipped against the same weights with
# Fling/Drag pairs 0.40-0.60 m apart and without PickPlace, paired.
#   fcbv evaluate --config configs/eval/max-width-v6-cpu.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net v6 grasps 0.40-0.60 m without PickPlace, policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, max_grasp_width: 0.60, primitives: [fling, drag, done]}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 1
out: runs/eval-max-width-v6-cpu
paired_with: [FCBV-Net (zoo fcbv-cpu v6)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
