# Do the zoo's fcbv-cpu v6's widest flings cost it (PolicyConfig.max_grasp_width)? On the CPU
# table's starts its flings held 0.60 m apart or more gained +0.044 coverage each against +0.12
# for 0.30-0.60 m (docs/results/cpu/diagnostics.md), and on the demo's long-sleeved top it flings
# by the sleeve ends. v6 as shipped (Fling/Drag pairs >= 0.40 m) against the same with pairs at
# most 0.60 m apart where a candidate pair fits, alone and without PickPlace, on validation
# starts (seed 1), paired.
#   fcbv evaluate --config configs/eval/max-width-v6-validation.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net v6 grasps 0.40-0.60 m, policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, max_grasp_width: 0.60}}
  - {name: FCBV-Net v6 grasps 0.40-0.60 m without PickPlace, policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, max_grasp_width: 0.60, primitives: [fling, drag, done]}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1              # validation starts: other garments' crumples than the table's seed 0
batch_size: 4
workers: 2
out: runs/eval-max-width-v6-validation
paired_with: [FCBV-Net (zoo fcbv-cpu v6)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
