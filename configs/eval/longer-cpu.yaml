# Does FCBV-Net gain from longer training on the same transitions? One run on the CPU table's
# unseen starts (seed 0): FCBV-Net on the round-3 transitions (oracle + self-supervised round +
# re-labels, configs/fcbv-cpu-relabelled-long.yaml) after 16 epochs and after 8 (the same run's
# checkpoint; the learning rate decays per epoch, so it is the 8-epoch run's end state), both at
# 0.40 m grasps (the width chosen for this recipe on validation starts,
# configs/eval/grasp-width-cpu.yaml); the zoo's fcbv-cpu v5 (the 8-epoch recipe trained once
# before); Sim-SF on the oracle data (the best Sim-SF of the iterative table);
# UGM-PolicyTransfer, random actions and the oracle.
#   fcbv evaluate --config configs/eval/longer-cpu.yaml
methods:
  - {name: FCBV-Net 16 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled-long/checkpoints/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net 8 epochs, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled-long/checkpoints/epoch-7.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net (zoo fcbv-cpu v5), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/5/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Sim-SF (CPU scale), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2
out: runs/eval-longer-cpu
paired_with: [FCBV-Net 16 epochs, FCBV-Net 8 epochs, Sim-SF (CPU scale)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
