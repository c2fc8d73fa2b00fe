# The shipped model (December 22): the previous shipped recipe (synth_cpu.yaml) with
#  - the fast encoder layout (stem 4x4 at stride 4, last stage at stride 1: 20.5 M instead of 72.2 M
#    multiply-adds, 3.2-5.0 ms instead of 10-15 ms per frame in a Chromium worker; same single-frame
#    error in a short run, docs/tracker/encoder_runtime.md), issue #12;
#  - the appearance augmentation that helped on a held-out identity (docs/training/identity_split/),
#    issue #13;
#  - shards written with the "perspective" head-pose method (3.3 vs 4.6 deg median rotation error,
#    docs/headpose/): webeyetrack synth dataset --n 50000 --seed 2 --subjects 120 --workers 2
#    --head-pose-method perspective --out data/synth/shards (the card records the method).
# Stage 1 runs 3 epochs (the session's time; the previous recipe has 5, whose val error was within
# 1 % of its best after epoch 2), as the December 21 candidate did.
# The December 21 candidate was this recipe with the landmark eye features as head inputs and
# embedding dropout (--set model.eye_features=true model.embedding_dropout=0.5):
# worse than the then-shipped model in sessions (3.04 / 3.67 vs 2.29 / 2.41 cm), not shipped
# (docs/training/eye_feature_head/README.md).
out_dir: data/runs/synth_cpu_fast  # data/ is git-ignored
data:
  dirs: [data/synth/shards]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
stage1:
  epochs: 3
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
  # the embedding readout after the gain and offset (webeyetrack/tracker/correction.py): ridge 8,
  # chosen on sessions 0-5 and checked on 6-11 (docs/tracker/embedding_readout.md). Its ridge is
  # relative to max(the calibration's embedding variance, a floor of half the validation subjects'
  # median still-head variance, written in the card at export), so a face whose eyes do not move
  # (a still photo) is not read as gaze.
  correction_embedding_ridge: 8.0
  # the response map before the gain (docs/tracker/response_map.md) is off: it helped the 12
  # benchmark sessions (grace_hopper faces on monitors) but not the same faces on paired screens,
  # the live sessions or a held-out identity, so the shipped card has none
  correction_response_map: false
  correction_embedding_floor_fraction: 0.5
eval:
  repeats: 3
export:
  out_dir: models_tfjs/blazegaze
  notes: >-
    CPU run on 2 shared cores (December 22): stage 1 for 3 epochs on the training frames of the
    synthetic engine's 50k set (version synth-2, 120 subjects, variations of the two shipped
    identities; 18 validation and 18 test subjects held out whole), written with the "perspective"
    head-pose method, which the card's geometry section tells the trackers to use. Fast encoder
    layout (stem 4x4 at stride 4, last stage at stride 1: 20.5 M instead of the paper layout's
    72.2 M multiply-adds), appearance augmentation in stage 1 (colour gain, desaturation, gamma,
    blur). MAML 1000 steps on 12 pose groups per training subject, both support splits
    meta-trained and the one with the lower validation error kept; the output correction's ridges
    (gain 0.003, offset 0) as for the previous model, then (December 22, tenth session) the
    embedding readout, ridge 8, with its variance floor from the validation subjects. Against the
    previous (paper-layout) model:
    single frames 5.87 vs 6.01 cm at k = 9; synthetic sessions of 12 faces outside every training
    set 2.29 / 2.81 cm (head still / moved) vs 2.38 / 2.68, with the readout 1.80 / 2.50. Figures:
    docs/training/fast_layout/, docs/tracker/embedding_readout.md.
