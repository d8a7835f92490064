# X_in with each point's centred coordinates beside F_feat (configs/fcbv-cpu-f-feat-xyz.yaml)
# against the 8-epoch CPU-scale FCBV-Net, both 1,040-1,041 steps on the same transitions, on the
# CPU table's 20 unseen starts (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/inputs-cpu.yaml
methods:
  - {name: FCBV-Net (CPU scale), policy: fcbv, checkpoint: runs/fcbv-cpu/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net F_feat + xyz, policy: fcbv, checkpoint: runs/fcbv-cpu-f-feat-xyz/best.ckpt, selection: {num_points: 1024}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-inputs-cpu
paired_with: [FCBV-Net (CPU scale)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
