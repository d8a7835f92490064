# FCBV-Net trained on the oracle's transitions plus the self-supervised round 2
# (configs/fcbv-cpu-self-supervised.yaml) against the model that collected round 2 (the 14-epoch
# model of the oracle data alone), Sim-SF on the oracle data (configs/sim-sf-cpu.yaml) and on the
# same oracle + round-2 transitions (configs/sim-sf-cpu-self-supervised.yaml), and random actions,
# on the CPU table's 20 unseen starts (configs/eval/cpu.yaml).
#   fcbv evaluate --config configs/eval/self-supervised-cpu.yaml
methods:
  - {name: FCBV-Net 14 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-long/best.ckpt, selection: {num_points: 1024}}
  - {name: FCBV-Net + self-supervised round, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
  - {name: Sim-SF + self-supervised round, policy: sim_sf, checkpoint: runs/sim-sf-cpu-self-supervised/best.ckpt}   # configs/sim-sf-cpu-self-supervised.yaml
  - {name: Random, policy: random}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-self-supervised-cpu
paired_with: [FCBV-Net 14 epochs, Sim-SF (CPU scale), Sim-SF + self-supervised round, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
