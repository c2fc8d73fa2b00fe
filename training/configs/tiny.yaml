# Smoke-test size: trains end to end in well under a minute on 2 CPU cores (used by the tests,
# which override data.dirs and out_dir).
out_dir: data/runs/tiny
data:
  dirs: [data/toy]
  val_fraction: 0.2
  test_fraction: 0.2
model:
  stem_channels: 4
  stage_channels: [4, 4, 8, 8, 8]
  blocks_per_stage: 0
  decoder_channels: [8, 4, 4, 4, 4]
stage1:
  epochs: 2
  batch_size: 8
  max_steps_per_epoch: 6
maml:
  steps: 20
  tasks_per_step: 2
  support_size: 9
  query_size: 20
  inner_steps: 3
  inner_lr: 0.01
  inner_lr_sweep: [0.00001, 0.01]
  val_tasks_per_subject: 2
eval:
  repeats: 1
export:
  out_dir: data/runs/tiny/tfjs
