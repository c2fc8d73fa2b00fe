# The shipped model (December 24, nineteenth session, issue #13): the previous shipped model
# (synth_cpu_fast.yaml, December 22) fine-tuned for one epoch with painted identities added to its
# data, so that a face built from neither photo is not new to it. Shipped by the rule written before
# its figures (docs/training/painted_ft/README.md). Measured first (benchmarks/calibration_correction.py --painted): on six faces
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
# Stage 1 starts from the December 22 model's weights (1 epoch at half the recipe's rate), then MAML
# and the card's correction as before. Those weights are in git history:
#   mkdir -p data/init && git show 05f808c:models_tfjs/blazegaze/keras/blazegaze.h5 > data/init/blazegaze_synth_cpu_fast.h5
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
  init_weights: data/init/blazegaze_synth_cpu_fast.h5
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
  out_dir: models_tfjs/blazegaze
  notes: >-
    CPU run on 2 shared cores (December 24): the December 22 model (synth_cpu_fast.yaml: fast
    encoder layout, appearance augmentation, perspective head pose, 3 epochs on the 50k set of the
    two photo identities) fine-tuned for one epoch at learning rate 5e-4 on that set plus 28,708
    frames of 120 painted subjects (painted0-89, faces built from neither photo), 168 training
    subjects, 36 validation and 36 test subjects held out whole; MAML 1000 steps, the output
    correction as before (gain ridge 0.003, embedding readout ridge 8 with its variance floor).
    Against the December 22 model (card correction, cm, calibration / head still / moved):
    12 sessions of painted faces no training set uses 1.27 / 2.24 / 4.16 vs 1.90 / 2.68 / 5.06;
    8 live-protocol sessions of such faces 1.60 / 2.05 / 3.43 vs 1.86 / 2.18 / 4.47; photo faces,
    12 sessions 0.95 / 1.75 / 2.31 vs 0.94 / 1.86 / 2.54 and the live protocol's 16 faces
    1.26 / 1.49 / 3.34 vs 1.16 / 1.43 / 2.97. Uncalibrated on new faces 5.4-5.7 cm instead of 11-12.
    Single frames on the 13 photo test subjects both sets share 6.15 vs 6.16 cm at k = 9.
    Figures: docs/training/painted_ft/.
