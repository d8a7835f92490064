# Tiny settings for tests/test_paper_scale_script.py: as the tiny collections.
batch_size: 2
sim:
  garments: {edge_length: 0.05}
  camera: {num_points: 300}
  primitives: {grasp_radius: 0.04}
