# Experiment (December 24, fifteenth session), NOT shipped: a cheaper encoder layout taught by the
# shipped model (issue #12: BlazeGaze <= 5 ms per frame in every live session, without losing
# accuracy). docs/training/fast_layout/distill/README.md has the figures.
#  - stage 0 at stride 2, model.stage_strides [2, 2, 2, 1, 1] (stem 4x4 at stride 4 unchanged):
#    9.7 M instead of 20.5 M multiply-adds, the same weights' shapes, 512-d embedding and trackers;
#  - stage 1 starts from the teacher's weights (stage1.init_weights) and pulls its embedding toward
#    the teacher's on the same augmented patch (stage1.distill_teacher, beta_distill 1), 2 epochs at
#    half the learning rate; MAML on the pose-group support split;
#  - the teacher is the shipped model (models_tfjs/blazegaze/keras/, trained with
#    synth_cpu_fast.yaml). A student that ships in its place overwrites those files: copy them
#    elsewhere first and point the two paths there, or the recipe loses its teacher.
# Live 2.5-2.9 ms per frame against 3.7-4.5, single frames 5.73 vs 5.87 cm at k = 9, 12 sessions of
# calibration_correction.py level after the head moves (2.58 vs 2.54 cm), but on the live
# protocol's larger head moves (8 sessions, benchmarks/track_sessions.mjs) 3.99 against 3.19 cm.
#
# Everything else is the teacher's recipe, whose notes follow.
#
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
out_dir: data/runs/fast_s2_distill  # data/ is git-ignored
data:
  dirs: [data/synth/shards]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [2, 2, 2, 1, 1]
stage1:
  epochs: 2
  learning_rate: 0.0005
  init_weights: models_tfjs/blazegaze/keras/blazegaze.h5
  distill_teacher: models_tfjs/blazegaze/keras/encoder.h5
  beta_distill: 1.0
  max_val_samples: 1000
  colour_gain: 0.25
  saturation: 0.6
  gamma: 0.4
  blur_prob: 0.3
maml:
  steps: 1000
  support_mode: pose_group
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
  out_dir: data/runs/fast_s2_distill/tfjs
  notes: >-
    CPU run on 2 shared cores (December 24): the encoder layout with stage 0 at stride 2 (stem 4x4
    at stride 4, stage strides 2, 2, 2, 1, 1: 9.7 M multiply-adds, against 20.5 M for the model it
    replaces and 72.2 M for the paper layout), taught by the model shipped on December 22
    (models_tfjs/blazegaze/keras/ at the time): stage 1 starts from its weights and, besides the
    usual losses, pulls the embedding toward the teacher's on the same augmented patch (relative
    squared error, weight 1), 2 epochs at learning rate 5e-4 on the training frames of the
    synthetic engine's 50k set (version synth-2, 120 subjects, variations of the two shipped
    identities; 18 validation and 18 test subjects held out whole), written with the "perspective"
    head-pose method, which the card's geometry section tells the trackers to use; appearance
    augmentation (colour gain, desaturation, gamma, blur). MAML 1000 steps on 12 pose groups per
    training subject with the pose-group support split, inner rate chosen on validation subjects
    (0.001); the output correction as for the teacher (gain 0.003, offset 0, embedding readout
    ridge 8 with its variance floor from the validation subjects; ridge 8 against 16 chosen on
    sessions 0-11). Against the teacher: single frames 5.73 vs 5.87 cm at k = 9; synthetic sessions
    of 12 faces outside every training set, card correction, 1.62 / 2.58 cm (head still / moved)
    vs 1.86 / 2.54; on the live protocol's sessions through webeyetrack track (8 faces, head 5-8 cm
    nearer or farther) 1.51 / 3.99 vs 1.54 / 3.19, so not shipped. Figures:
    docs/training/fast_layout/distill/.
