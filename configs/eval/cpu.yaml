# The CPU-scale table (docs/results.md "Ours at CPU scale"): the zoo's default FCBV-Net against
# Sim-SF trained on the same transitions, UGM-PolicyTransfer on the same F_feat, random actions
# and the oracle, on the same 20 seeded unseen starts, at most 8 actions, as the paper. The last
# stage of examples/recipe_cpu.sh:
#   fcbv evaluate --config configs/eval/cpu.yaml
# FCBV-Net is fcbv-cpu v6 (configs/fcbv-cpu.yaml + configs/fcbv-cpu-relabelled.yaml: the oracle's
# 1,300, the round-2 model's 400 and the oracle's re-labels, 8 epochs) with the 0.40 m grasps chosen
# on validation starts; Sim-SF is configs/sim-sf-cpu.yaml + configs/sim-sf-cpu-relabelled.yaml on
# those transitions, 8 epochs (its lowest validation loss came after the 8th, so its best
# checkpoint is also the state an 8-epoch FCBV-Net ships), with its own best grasp rule (the
# default; 0.40 m lowers it); Sim-SF on
# the oracle data alone was the strongest Sim-SF before. Unseen garments only at CPU scale (our
# choice, for time; configs/eval/paper.yaml runs both conditions).
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Sim-SF (same transitions), policy: sim_sf, checkpoint: runs/sim-sf-cpu-relabelled/checkpoints/best.ckpt}
  - {name: Sim-SF (oracle data), policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt}
  - {name: UGM-PolicyTransfer (CPU F_feat), policy: ugm, features: runs/f_feat-cpu.pt, selection: {num_points: 1024}}
  - {name: Random, policy: random}
  - {name: Oracle, policy: oracle}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 0
batch_size: 4
workers: 2          # our choice: methods side by side, one per core of a 2-core CPU (results as one process)
out: runs/eval-cpu
paired_with: [Random, Sim-SF (same transitions), FCBV-Net (zoo fcbv-cpu v6)]   # the must-beat references, trial by trial
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
