# The 14-epoch models: the zoo's fcbv-cpu (configs/fcbv-cpu-long.yaml) against the same training
# with centred coordinates beside F_feat in X_in (configs/fcbv-cpu-f-feat-xyz-long.yaml), on the
# CPU table's 20 unseen starts (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/inputs-long-cpu.yaml
methods:
  - {name: FCBV-Net 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-long/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net F_feat + xyz 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-f-feat-xyz-long/best.ckpt, selection: {num_points: 1024}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-inputs-long-cpu
paired_with: [FCBV-Net 14 epochs]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
