# Every SimConfig field with its default (generated from the dataclasses; do not edit by hand:
#   python -c "from fcbv.sim.env import write_default_sim_yaml; write_default_sim_yaml()").
# Use it as a template: fcbv demo --config my.yaml, or override one field with
#   --sim.cloth.substeps 8
garments:
  edge_length: 0.02  # target mean edge (m); our choice: 1.5k-4k vertices per top
  layer_gap_ratio: 0.8  # front-layer height / mean edge; the simulator's self-collision distance uses the same ratio, so the flat state is at rest
  min_angle: 30.0  # Triangle's minimum angle (degrees, its "q" switch); our choice
  max_area_factor: 0.62  # Triangle's max area / edge_length^2; tuned so the mean edge is edge_length (an equilateral triangle has area 0.433 h^2)
  min_clearance_ratio: 1.0  # outline parts must stay this many edges apart
  landmark_radius_ratio: 1.6  # landmark = vertices within this many edges of a point
  base_seed: 20240607  # our choice; rng per garment is default_rng([base_seed, id])
  num_train: 450  # paper: CLOTH3D tops, 450 train instances
  num_unseen: 49  # paper: 49 unseen instances (499 in all)
  unseen_only_style_prob: 0.35  # share of unseen garments of an unseen-only style
  max_sample_tries: 50  # redraws until a parameter set gives a clean outline
  # --- shape parameter ranges ----------------------------------------------------------
  train:
    body_width: [0.44, 0.56]  # chest width at the underarm
    body_length: [0.62, 0.74]  # hem to neck-side point, regular tops
    crop_length_ratio: [0.7, 0.8]  # crop top length / body_length
    tunic_length_ratio: [1.18, 1.32]  # tunic length / body_length
    hem_flare: [0.0, 0.08]  # hem half-width / chest half-width - 1
    shoulder_width_ratio: [0.88, 1.0]  # shoulder-tip span / body_width
    shoulder_drop: [0.02, 0.045]  # shoulder tip below neck-side point
    neck_width: [0.15, 0.2]  # neck opening width
    neck_depth: [0.05, 0.1]  # neck opening depth below neck-side point
    armhole_depth: [0.19, 0.24]  # shoulder tip to underarm, vertically
    short_sleeve_length: [0.17, 0.24]  # along the sleeve's top seam
    long_sleeve_length: [0.5, 0.6]  # along the sleeve's top seam
    sleeve_width: [0.13, 0.17]  # cuff opening of a short sleeve
    long_cuff_width: [0.09, 0.12]  # cuff opening of a long sleeve
    sleeve_angle_deg: [15.0, 35.0]  # sleeve axis below horizontal
    strap_width: [0.05, 0.08]  # tank-top strap width at the shoulder
  unseen:
    body_width: [0.4, 0.6]  # chest width at the underarm
    body_length: [0.58, 0.78]  # hem to neck-side point, regular tops
    crop_length_ratio: [0.66, 0.84]  # crop top length / body_length
    tunic_length_ratio: [1.12, 1.3]  # tunic length / body_length
    hem_flare: [0.0, 0.14]  # hem half-width / chest half-width - 1
    shoulder_width_ratio: [0.82, 1.04]  # shoulder-tip span / body_width
    shoulder_drop: [0.01, 0.055]  # shoulder tip below neck-side point
    neck_width: [0.13, 0.23]  # neck opening width
    neck_depth: [0.04, 0.13]  # neck opening depth below neck-side point
    armhole_depth: [0.18, 0.26]  # shoulder tip to underarm, vertically
    short_sleeve_length: [0.15, 0.27]  # along the sleeve's top seam
    long_sleeve_length: [0.46, 0.64]  # along the sleeve's top seam
    sleeve_width: [0.12, 0.18]  # cuff opening of a short sleeve
    long_cuff_width: [0.08, 0.13]  # cuff opening of a long sleeve
    sleeve_angle_deg: [10.0, 42.0]  # sleeve axis below horizontal
    strap_width: [0.045, 0.095]  # tank-top strap width at the shoulder
  batwing_armhole_ratio: [0.42, 0.55]  # underarm depth / length
  batwing_sleeve_length: [0.3, 0.42]  # along the top seam (m)
  batwing_sleeve_angle_deg: [8.0, 22.0]  # below horizontal
  merge_tolerance: 1.0e-06  # merge vertices closer than this * bbox diagonal (UV seams)
  metre_max_extent: 5.0  # a garment larger than this (m) must be in cm or mm
  metre_extent_range: [0.3, 1.5]  # largest extent of a real top (m)
  unit_candidates: [0.01, 0.001]  # cm, then mm, as metre factors
  plausible_size_range: [0.2, 2.0]  # size across a loaded top (m), else an error asking for its scale; our choice: a child's tank top to a T-pose long sleeve, with margin
  seam_band_ratio: 0.1  # |depth| below this * half the depth extent -> seam vertex
  max_faces: 20000  # a file with more triangles is refused before any work; our choice: 3x the densest procedural top at the default edge length (3k-6.5k faces), since simulation time grows with the particles and a 200k-face scan would run for minutes per action
  remesh: auto  # "always": re-triangulate the flat outline at edge_length; "never": keep the file's triangles; "auto" (our choice): keep them only where the edges already suit the simulator
  remesh_keep_edge_range: [0.5, 1.6]  # "auto" keeps a mesh whose flat edges lie in this many edge_length ... (the generator's own spread, 99.8 % of its edges)
  remesh_keep_fraction: 0.99  # ... for at least this share of its edges
  max_side_overlap: 1.5  # a flattened side whose faces cover its outline this many times over folds onto itself and is refused; our choice: 13 public tops measure 1.00-1.11 (docs/garments.md)
  outline_simplify_ratio: 0.25  # outline detail below this * edge_length is smoothed away
  outline_corner_deg: 45.0  # outline turns sharper than this stay corners of the new mesh
  min_opening_ratio: 1.0  # outline runs (openings, seams) and corners closer than this * edge_length join their neighbours; our choice: keeping them would need edges shorter than the target
cloth:
  fps: 60  # our choice: frame rate at which grippers get new targets and states are checked
  substeps: 16  # our choice: 960 Hz; a particle at the 8 m/s speed cap moves < the 1.6 cm contact distance per substep
  iterations: 1  # our choice: small steps beat iterations (Macklin et al. 2019)
  gravity: -9.81  # m/s^2 along z
  areal_density: 0.2  # kg/m^2 per layer; our choice, a cotton jersey t-shirt
  stretch_compliance: 1.0e-08  # m/N; our choice, near-inextensible like FleX's stretch stiffness 1
  bend_compliance: 0.5  # m/N on the opposite-vertex distance at bend_reference_edge; our choice, floppy jersey
  bend_reference_edge: 0.02  # m; compliance scales with (mean edge / this)^2 so folds behave alike at any resolution
  relaxation: 1.5  # our choice: over-relaxation of the Jacobi average
  velocity_damping: 0.5  # 1/s, our choice: velocity decays as exp(-damping t)
  air_drag: 0.35  # kg/m^3 = rho_air * C_d / 2 per layer; our choice: 1.2 * 1.2 / 2, halved for two stacked layers
  max_speed: 8.0  # m/s; our choice, clamps particle speed (FleX's maxSpeed)
  contact_distance_ratio: 0.8  # self-contact distance / mean edge length; > 1/sqrt(3) so no particle slips through a triangle; equals GarmentConfig.layer_gap_ratio
  self_friction: 0.5  # our choice: cloth-on-cloth friction coefficient
  table_thickness: 0.004  # m; our choice: particles rest this high above the table plane z = 0
  table_static_friction: 0.8  # our choice: cotton on a wooden table
  table_kinetic_friction: 0.6  # our choice
  position_bound: 20.0  # m from the origin; a particle beyond is an explosion
  max_strain: 4.0  # an edge longer than this times its rest length is an explosion
  contact_margin_ratio: 0.5  # our choice: contact lists search this fraction of the contact distance beyond it
  contact_list_interval: 4  # our choice: substeps between contact-list rebuilds (Verlet list)
  contact_capacity: 32  # our choice: candidate contacts kept per particle
  tether_slack: 1.0  # long-range attachments may stretch to this times the rest geodesic distance
  hash_grid_dim: 32  # our choice: buckets per axis of the hash grid (it wraps, so small is fine on CPU)
  use_cuda_graph: true  # record a frame's substeps as a CUDA graph on GPU devices
camera:
  image_size: 192  # paper: 192x192 projected plane for the heatmaps, so observation pixels ARE action pixels
  height: 2.0  # our choice: high enough to keep perspective mild (a 1 cm fold moves a point < 0.5 px)
  position: null  # None (the policy's camera): overhead, `height` m above the origin, image rows along -y. Else the centre of a second view in world metres, e.g. a robot's depth camera beside the table, looking at `look_at` with the image's top towards +y (rendering and re-projection tests; the policy always observes through the overhead camera)
  look_at: [0.0, 0.0, 0.0]
  fov_deg: 51.28  # our choice: vertical (= horizontal) field of view covering 2 * 2.0 * tan(25.64 deg) = 1.92 m of table, i.e. 1 cm per pixel: the widest flat top of the registry (a long sleeve, 1.71 m sleeve to sleeve) fits with margin
  num_points: 10000  # paper: N = 10,000 points per observation
  max_resample_rounds: 4  # our choice: rounds of re-sampling rays that slipped past a silhouette edge before the remainder is filled with repeated hits
  below_table_depth: 0.02  # our choice: garment particles that sink up to this far into the table (solver tolerance) are still seen; metres
  env_spacing: 10.0  # our choice: smallest pitch of the environment grid in the shared ray-casting mesh, metres; it grows automatically when a garment strays further (see build_env_scene)
  table_color: [0.62, 0.55, 0.47]  # our choice: light grey-brown table, distinct from every garment colour below
  outside_palette: [[0.7, 0.12, 0.12], [0.12, 0.3, 0.7], [0.1, 0.5, 0.22], [0.75, 0.45, 0.05], [0.45, 0.15, 0.6], [0.05, 0.5, 0.55], [0.2, 0.2, 0.25], [0.7, 0.2, 0.45]]  # our choice: saturated, mid-dark outside colours; garment i uses entry (garment_id or crc32(name)) % len(palette)
  inside_tint: [0.95, 0.93, 0.85]  # our choice: the inside (lining / reverse of the fabric) is the outside colour mixed towards a pale tint, so inside and outside differ clearly in both brightness and saturation
  inside_mix: 0.65
  texture_period: 0.08  # our choice: check texture period in canonical (u, v) units (u, v in [0, 1]): ~12 checks across a garment, so local appearance tells positions apart
  texture_contrast: 0.25  # our choice: relative darkening of every other check
  light_direction: [-0.3, 0.2, 1.0]  # our choice: Lambert shading, light from above and slightly front-left, plus ambient term
  ambient: 0.35
coverage:
  cell_size: 0.004  # our choice: 4 mm cells. Cell-centre sampling errs only along the outline: about perimeter * cell_size / 4 in absolute terms, i.e. < 0.5 % for a 0.4 m square (typically far less: errors of opposite sign cancel) and less for a full-size top
  reward_alpha: 2.0  # paper: reward r = max(tanh(alpha * delta_coverage), 0) with alpha = 2
primitives:
  grasp_radius: 0.025  # m; our choice: a two-finger gripper pinches about this much cloth
  grasp_patch_ratio: 2.0  # our choice: it pinches one patch of cloth, up to this x radius along the cloth
  approach_speed: 1.0  # m/s; our choice: free moves between commands
  settle_time: 1.0  # s; our choice: simulated after the script before the next observation
  settle_speed: 0.02  # m/s; our choice: settling ends early once every particle is slower
  settle_check_interval: 0.25  # s; our choice: how often settling checks speeds
  fling:
    lift_height: 0.75  # m; our choice: most tops (0.5-0.85 m) hang clear of the table
    lift_speed: 1.0  # m/s; our choice, a UR5-like arm speed
    min_width: 0.15  # m; our choice: grippers never closer (collision margin)
    max_width: 0.9  # m; our choice: reach of two arms side by side
    stretch_ratio: 0.9  # our choice: separation = this x rest distance of the grasp points
    stretch_speed: 0.5  # m/s; our choice
    forward_distance: 0.35  # m; our choice, FlingBot's fling stroke
    fling_speed: 1.6  # m/s; our choice, FlingBot's fast stroke
    lay_height: 0.03  # m; our choice: release height above the table
    lay_speed: 1.0  # m/s; our choice: pull back and down while the garment floats
    max_back_distance: 0.5  # m; our choice: bound on the pull-back
  drag:
    height: 0.03  # m; our choice: the grasped edge slides just above the table
    distance: 0.2  # m; our choice
    speed: 0.3  # m/s; our choice
  pick_place:
    height: 0.15  # m; our choice: carry height
    place_height: 0.02  # m; our choice: release height above the table
    speed: 0.5  # m/s; our choice
crumple:
  drops: [1, 2]  # number of lift-and-drops, inclusive range
  drop_height: [0.25, 0.6]  # m, height of the lifted point
  drop_offset: 0.15  # m, lifted point moves up to this far in x and y
  twist_probability: 0.5  # chance of a twist after the drops
  twist_height: [0.15, 0.35]  # m
  twist_angle: [1.5707963267948966, 4.71238898038469]  # rad, magnitude; sign random
  twist_steps: 6  # straight moves approximating the turn
  drop_wait: 0.6  # s the dropped garment falls before the next lift
  speed: 1.0  # m/s of the lifting gripper
  centre_offset: 0.1  # m; the settled garment is shifted to a random point this close to the origin
