# Tiny settings for tests/test_paper_scale_script.py: 2 trials per condition, at most 2 actions
# (FinalCov after 2),
# coarse garments seen by 300 points.
trials: 2
max_actions: 2
final_actions: 2
batch_size: 2
sim:
  garments: {edge_length: 0.05}
  camera: {num_points: 300}
  primitives: {grasp_radius: 0.04}
