# Candidate (twenty-fourth session, issue #13): the painted480 fine-tune's stage-1 weights
# (synth_cpu_painted480.yaml) with MAML run again as the December 25 model's was chosen: pose-group
# support split, inner rate 0.001. Both painted480 candidates took the random split (by 0.001 on the
# validation subjects) and lost after the head moved; this tests whether that choice is why. Stage 1
# runs for zero epochs. Rule: docs/training/painted480/README.md (written before this candidate existed).
out_dir: data/runs/painted480_pg
data:
  dirs: [data/synth/painted480, data/synth/photo_replay]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
stage1:
  epochs: 0
  learning_rate: 0.0005
  init_weights: data/runs/painted480/stage1/best.h5
  max_val_samples: 1000
  colour_gain: 0.25
  saturation: 0.6
  gamma: 0.4
  blur_prob: 0.3
maml:
  steps: 1000
  support_mode: pose_group
  max_train_groups_per_subject: 12
  inner_lr_sweep: [0.001]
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
    CPU run on 2 shared cores (twenty-fourth session, candidate): the painted480 fine-tune's encoder
    (synth_cpu_painted480.yaml) with the December 25 model's stage-2 procedure (pose-group support
    split, inner rate 0.001) instead of the one its sweep chose. Rule and figures:
    docs/training/painted480/.
