# The global decoder level trained to 14 epochs (configs/fcbv-cpu-global-long.yaml) against the
# 14-epoch model without it (the zoo's fcbv-cpu), on the CPU table's 20 unseen starts
# (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/decoder-long-cpu.yaml
methods:
  - {name: FCBV-Net 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-long/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net global level 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-global-long/best.ckpt, selection: {num_points: 1024}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-decoder-long-cpu
paired_with: [FCBV-Net 14 epochs]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
