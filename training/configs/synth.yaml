# BlazeGaze on the synthetic engine's shards (`webeyetrack synth dataset --out data/synth/shards --n 50000 --seed 2 --subjects 120`).
# Paper values are the defaults in training/blazegaze/config.py; this file only says where the
# data is and what a 2-core CPU run can afford. On a real machine raise stage1.epochs to 20.
out_dir: data/runs/synth  # data/ is git-ignored
data:
  dirs: [data/synth/shards]
stage1:
  epochs: 20
maml:
  steps: 1000
  # the paper's 1e-5 barely moves a 16-16-2 head; measured against larger rates on validation subjects
  inner_lr_sweep: [0.00001, 0.001, 0.01, 0.1]
export:
  out_dir: models_tfjs/blazegaze
