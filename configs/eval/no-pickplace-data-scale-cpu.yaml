# Do the PickPlaces of the data-scale models hold them back? On the CPU-scale table's starts the
# 5,200-transition model picks-and-places in 26 % of its actions and loses 0.074 coverage with
# each (docs/results/data-scale-cpu/diagnostics.md), while its flings gain more than the 1,300
# model's. Each model as shipped beside the same model allowed only Fling, Drag and Done, on the
# identical seeded unseen starts of the table (2-core CPU); checkpoints of examples/data_scale.sh.
#   fcbv evaluate --config configs/eval/no-pickplace-data-scale-cpu.yaml
methods:
  - {name: FCBV-Net oracle 1300, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 1300 without PickPlace, policy: fcbv, checkpoint: runs/fcbv-cpu/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, primitives: [fling, drag, done]}}
  - {name: FCBV-Net oracle 5200, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net oracle 5200 without PickPlace, policy: fcbv, checkpoint: runs/fcbv-cpu-x4/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, primitives: [fling, drag, done]}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-no-pickplace-data-scale-cpu
paired_with: [FCBV-Net oracle 1300, FCBV-Net oracle 5200]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
