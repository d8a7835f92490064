# Tiny settings for tests/test_paper_scale_script.py (stacked by scripts/paper_scale.sh with
# OVERLAY=tests/paper_scale_tiny): two coarse garments at a time, two actions each, 300 points.
target: 4
batch_size: 2
max_steps: 2
sim:
  garments: {edge_length: 0.05}
  camera: {num_points: 300}
  primitives: {grasp_radius: 0.04}
