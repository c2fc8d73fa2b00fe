# Candidate (nineteenth session, issue #13): the shipped model (synth_cpu_fast.yaml) fine-tuned for
# one epoch with painted identities added to its data, so that a face built from neither photo is
# not new to it. Measured first (benchmarks/calibration_correction.py --painted): on six faces
# painted from identities no training set uses, the shipped model answers 11 cm off before
# calibration, about as far as always answering the screen centre, and 2.76 / 6.36 cm after it
# (head still / moved); a model trained with painted0-29 answered 6.4 cm off before calibration.
#
# Data: the shipped model's shards (both photos, 120 subjects) + data/synth/painted30 (painted0-29,
# 2 subjects each) + data/synth/painted60b (painted30-89, one subject each):
#   webeyetrack synth dataset --n 18000 --seed 11 --subjects 60 --identities painted0-29 --workers 2 \
#       --head-pose-method perspective --out data/synth/painted30
#   webeyetrack synth dataset --n 18000 --seed 12 --subjects 60 --identities painted30-89 --workers 2 \
#       --head-pose-method perspective --out data/synth/painted60b
# The split is a seeded hash per subject (data.split_subjects); the photo subjects keep the shipped
# model's test set unless the added subjects push one over a boundary (checked after training).
# Stage 1 starts from the shipped weights (1 epoch at half the recipe's rate), then MAML and the
# card's correction as shipped.
out_dir: data/runs/painted_ft  # data/ is git-ignored
data:
  dirs: [data/synth/shards, data/synth/painted30, data/synth/painted60b]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
stage1:
  epochs: 1
  learning_rate: 0.0005
  init_weights: models_tfjs/blazegaze/keras/blazegaze.h5
  max_val_samples: 1000
  colour_gain: 0.25
  saturation: 0.6
  gamma: 0.4
  blur_prob: 0.3
maml:
  steps: 1000
  support_mode: best
  max_train_groups_per_subject: 12
  inner_lr_sweep: [0.00001, 0.001, 0.01, 0.03, 0.1, 0.3]
  correction_gain_ridge: 0.003
  correction_offset_ridge: 0.0
  correction_embedding_ridge: 8.0
  correction_response_map: false
  correction_embedding_floor_fraction: 0.5
eval:
  repeats: 3
export:
  out_dir: data/runs/painted_ft/tfjs
