# Tiny settings for tests/test_paper_scale_script.py, stacked after configs/sim-sf.yaml: slim
# decoders (the encoder stays ResNeXt-50), 3 epochs on the CPU.
trainer:
  max_epochs: 3
  accelerator: cpu
  enable_progress_bar: false
  enable_model_summary: false
model:
  class_path: fcbv.models.sim_sf.SimSF
  init_args:
    net:
      decoder_widths: [16, 8, 8, 8, 8]
      head_mlp: [8]
      primitive_mlp: [16]
      pair_mlp: [16]
data:
  class_path: fcbv.data.datamodule.GarmentDataModule
  init_args:
    batch_size: 2
    num_workers: 0
