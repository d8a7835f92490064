# Does averaging the scores of several resampled clouds help the zoo's fcbv-cpu v6
# (PolicyConfig.draws)? A decision reads a random 1,024 of the observation's 2,048 points, and
# its argmax moves with that subset (two draws of one state choose pixels a median ~10 px apart):
# v6 as shipped (one draw) against the average of 4 and of 8 draws, on validation starts (seed 1).
#   fcbv evaluate --config configs/eval/draws-v6-validation.yaml
methods:
  - {name: FCBV-Net (zoo fcbv-cpu v6), policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40}}
  - {name: FCBV-Net v6 4 draws, policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, draws: 4}}
  - {name: FCBV-Net v6 8 draws, policy: fcbv, checkpoint: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt, selection: {num_points: 1024, min_grasp_width: 0.40, draws: 8}}
conditions: [unseen]
trials: 20
max_actions: 8
seed: 1              # validation starts: other garments' crumples than the table's seed 0
batch_size: 4
workers: 2
out: runs/eval-draws-v6-validation
paired_with: [FCBV-Net (zoo fcbv-cpu v6)]
sim:
  garments: {edge_length: 0.025}
  camera: {num_points: 2048}
