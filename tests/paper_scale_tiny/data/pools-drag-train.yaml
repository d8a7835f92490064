# Tiny settings for tests/test_paper_scale_script.py: two coarse garments, two states each.
garments: 2
states: 2
batch_size: 2
sim:
  garments: {edge_length: 0.05}
  camera: {num_points: 300}
  primitives: {grasp_radius: 0.04}
