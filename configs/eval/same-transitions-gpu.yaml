# FCBV-Net against Sim-SF trained on the same transitions, every transition collected again on a
# GPU: the round-3 recipe of configs/fcbv-cpu-relabelled.yaml (the oracle's 1,300, 400 of the
# round-2 model's own with half random actions, the oracle's re-labels of a share of their
# states), both methods trained on it for 8 epochs with two seeds each, on the CPU table's
# unseen starts (seed 0), in one run. A GPU's simulator adds its parallel sums in a varying
# order, so these transitions and starts differ from the CPU's: the run replicates the CPU
# comparison (configs/eval/cpu.yaml) on other data. The zoo's fcbv-cpu v6 (trained on the CPU's
# transitions) is the bridge between the two.
#   fcbv evaluate --config configs/eval/same-transitions-gpu.yaml   (after the recipe stages that train its models)
methods:
  - {name: FCBV-Net, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net seed 1, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled-s1/checkpoints/last.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net best val, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/checkpoints/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Sim-SF, policy: sim_sf, checkpoint: runs/sim-sf-cpu-relabelled/checkpoints/best.ckpt}
  - {name: Sim-SF seed 1, policy: sim_sf, checkpoint: runs/sim-sf-cpu-relabelled-s1/checkpoints/best.ckpt}
  - {name: Sim-SF last, policy: sim_sf, checkpoint: runs/sim-sf-cpu-relabelled/checkpoints/last.ckpt}
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 20
workers: 1
device: cuda:0
model_device: cuda:0
out: runs/eval-same-transitions-gpu
paired_with: [FCBV-Net, Sim-SF, Random]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
