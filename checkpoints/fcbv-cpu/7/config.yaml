# lightning.pytorch==2.6.6
seed_everything: 0
trainer:
  accelerator: cpu
  strategy: auto
  devices: auto
  num_nodes: 1
  precision: null
  logger: null
  callbacks:
  - class_path: lightning.pytorch.callbacks.ModelCheckpoint
    init_args:
      dirpath: runs/fcbv-cpu-coverage-probe/checkpoints
      filename: best
      monitor: val/coverage_mae
      verbose: false
      save_last: null
      save_top_k: 1
      save_on_exception: false
      save_weights_only: false
      mode: min
      auto_insert_metric_name: true
      every_n_train_steps: null
      train_time_interval: null
      every_n_epochs: null
      save_on_train_epoch_end: null
      enable_version_counter: false
  - class_path: lightning.pytorch.callbacks.ModelCheckpoint
    init_args:
      dirpath: runs/fcbv-cpu-coverage-probe/checkpoints
      filename: last
      monitor: null
      verbose: false
      save_last: null
      save_top_k: 1
      save_on_exception: false
      save_weights_only: false
      mode: min
      auto_insert_metric_name: true
      every_n_train_steps: null
      train_time_interval: null
      every_n_epochs: null
      save_on_train_epoch_end: null
      enable_version_counter: false
  - class_path: lightning.pytorch.callbacks.LearningRateMonitor
    init_args:
      logging_interval: null
      log_momentum: false
      log_weight_decay: false
  fast_dev_run: false
  max_epochs: 4
  min_epochs: null
  max_steps: -1
  min_steps: null
  max_time: null
  limit_train_batches: null
  limit_val_batches: null
  limit_test_batches: null
  limit_predict_batches: null
  overfit_batches: 0.0
  val_check_interval: null
  check_val_every_n_epoch: 1
  num_sanity_val_steps: null
  log_every_n_steps: 5
  enable_checkpointing: null
  enable_progress_bar: false
  enable_model_summary: null
  accumulate_grad_batches: 1
  gradient_clip_val: null
  gradient_clip_algorithm: null
  deterministic: null
  benchmark: null
  inference_mode: true
  use_distributed_sampler: true
  profiler: null
  detect_anomaly: false
  barebones: false
  plugins: null
  sync_batchnorm: false
  reload_dataloaders_every_n_epochs: 1
  default_root_dir: runs/fcbv-cpu-coverage-probe
  enable_autolog_hparams: true
  model_registry: null
model:
  class_path: fcbv.models.fcbv_net.FCBVNet
  init_args:
    features: runs/f_feat-cpu.pt
    net:
      decoder:
        in_channels: 67
        set_abstractions:
        - samples: 512
          radius: 0.05
          neighbours: 16
          mlp:
          - 64
          - 64
          - 128
        - samples: 128
          radius: 0.12
          neighbours: 16
          mlp:
          - 128
          - 128
          - 256
        - samples: 32
          radius: 0.25
          neighbours: 16
          mlp:
          - 256
          - 256
        global_mlp: null
        propagations:
        - k: 3
          mlp:
          - 256
        - k: 3
          mlp:
          - 128
        - k: 3
          mlp:
          - 128
          - 64
        head:
        - 64
        dropout: 0.0
        norm: batch_norm
      head_mlp:
      - 64
      - 32
      embedding_dim: 8
      primitive_mlp:
      - 128
      - 64
      pair_mlp:
      - 64
      - 64
      image_size: 192
      rgb_mean: 0.5
      rgb_std: 0.5
      input_xyz: false
      coverage_mlp:
      - 32
    features_network: null
    features_use_rgb: false
    features_principal_frame: false
    input_features: f_feat
    features_frame: observed
    features_seed: 0
    lambda_heatmap:
    - 2500.0
    - 2500.0
    - 2500.0
    - 2500.0
    lambda_value: 2500.0
    lambda_class: 80.0
    class_reward_threshold: 0.3
    class_gate_scope: self_supervised
    self_supervised_class_weight: 0.01
    done_coverage: null
    class_weights: balanced
    annotated_weights:
    - 0.5
    - 1.0
    self_supervised_weights:
    - 0.04
    - 1.0
    dynamic_weight: prediction
    heatmap_average: cell_max
    negative_pairs: 4
    mixed_pairs: 4
    pair_min_pixels: 12.0
    lr: 0.003
    weight_decay: 1.0e-06
    lr_gamma: 0.97
    logged_heatmaps: 4
    lambda_coverage: 1000.0
    init_weights: checkpoints/fcbv-cpu/6/fcbv-cpu.ckpt
    trainable:
    - coverage_head
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    roots:
    - data/cpu/oracle
    batch_size: 8
    val_fraction: 0.2
    seed: 0
    augment:
      scale:
      - 0.8
      - 1.2
      rotation:
      - -3.141592653589793
      - 3.141592653589793
      flip_probability: 0.5
    transitions:
      heatmap_size: 192
      heatmap_sigma: 4.0
      num_points: 1024
      sampling_plans: true
    num_workers: 0
    mode: transitions
    pairs_per_epoch: 256
    cross_garment_probability: 0.5
    sim: null
    online: false
    collect: null
    online_transitions: 256
    online_val_transitions: 64
    state_gap: null
    state_gap_epochs: 1
    deformation_level: null
    deformation_level_epochs: 1
optimizer: null
lr_scheduler: null
ckpt_path: null
weights_only: null
