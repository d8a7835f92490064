# What the zoo's fcbv-cpu v6 loses to its PickPlaces (docs/results.md, CPU-scale table: -0.197
# coverage per PickPlace, carried a median 0.55 m): v6 as shipped and allowed only Fling, Drag and
# Done (PolicyConfig.primitives), on validation starts (seed 1), paired.
#   fcbv evaluate --config configs/eval/primitives-v6-validation.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net v6 without PickPlace, policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, primitives: [fling, drag, done]}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1              # validation starts: other garments' crumples than the table's seed 0
batch_size: 4
workers: 2
out: runs/eval-primitives-v6-validation
paired_with: [FCBV-Net (zoo fcbv-cpu v6)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
