# More widths on configs/eval/grasp-width-cpu.yaml's validation starts (seed 1; CPU starts are
# bit-identical from run to run, so its rows and these meet trial by trial): FCBV-Net after the
# re-labels at 0.50 m, the round-2 model and Sim-SF at 0.40 m.
#   fcbv evaluate --config configs/eval/grasp-width-2-cpu.yaml
methods:
  - {name: FCBV-Net + re-labels; 0.50 m, policy: fcbv, checkpoint: runs/fcbv-cpu-relabelled/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.50}}
  - {name: FCBV-Net + self-supervised round; 0.40 m, policy: fcbv, checkpoint: runs/fcbv-cpu-self-supervised/best.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: Sim-SF (CPU scale); 0.40 m, policy: sim_sf, checkpoint: runs/sim-sf-cpu/best.ckpt, selection: {min_grasp_width: 0.40}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1              # validation starts: other garments' crumples than the table's seed 0
batch_size: 4
workers: 2
out: runs/eval-grasp-width-2-cpu
paired_with: []
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
