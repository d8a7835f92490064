# Which FCBV-Net of configs/eval/longer-cpu.yaml to ship, chosen on validation starts (seed 1,
# not the table's seed 0): the 16-epoch run's best checkpoint, its state after 8 epochs, and the
# zoo's fcbv-cpu v5, all at 0.40 m grasps.
#   fcbv evaluate --config configs/eval/longer-validation-cpu.yaml
methods:
  - {name: FCBV-Net 16 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled-long/checkpoints/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net 8 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled-long/checkpoints/epoch-7.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v5), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/5/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1              # validation starts: other garments' crumples than the table's seed 0
batch_size: 4
workers: 2
out: runs/eval-longer-validation-cpu
paired_with: [FCBV-Net 8 epochs]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
