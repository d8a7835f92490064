# What a global level in the value decoder is worth, against the spread of training seeds: the
# 8-epoch CPU-scale FCBV-Net (configs/fcbv-cpu.yaml), the same with seed 1
# (configs/fcbv-cpu-seed1.yaml) and with a global level (configs/fcbv-cpu-global.yaml), all
# 1,041 steps on the same transitions, on the CPU table's 20 unseen starts (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/decoder-cpu.yaml
methods:
  - {name: FCBV-Net (CPU scale), policy: fcbv, checkpoint: runs/fcbv-cpu/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net seed 1, policy: fcbv, checkpoint: runs/fcbv-cpu-s1/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net global level, policy: fcbv, checkpoint: runs/fcbv-cpu-global/best.ckpt, selection: {num_points: 1024}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-decoder-cpu
paired_with: [FCBV-Net (CPU scale)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
