# Issue #12 candidate (twentieth session): the shipped model (synth_cpu_painted_ft.yaml) with a
# cheaper stage 0. Stage 0 runs at 32 x 128 x 24, the encoder's highest resolution; its two 5x5
# depthwise convs were 44-54 % of the encoder's time in TF.js wasm (benchmarks/encoder_kernels.mjs),
# and one such layer took 2.1-2.2 ms against 0.6-0.9 ms for a 3x3 one in Node. Same data, split and
# recipe as the shipped model; stage 1 warm-starts from its weights, each cut 5x5 kernel giving its
# centre 3x3 (stage1.warm_start):
#   mkdir -p data/init && cp models_tfjs/blazegaze/keras/blazegaze.h5 data/init/blazegaze_painted_ft.h5
#   (that is git show <this commit>:models_tfjs/blazegaze/keras/blazegaze.h5)
# The rule it is judged by is in docs/training/s0k3/README.md, written before its figures.
out_dir: data/runs/s0k3  # data/ is git-ignored
data:
  dirs: [data/synth/shards, data/synth/painted30, data/synth/painted60b]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
  stage_kernels: [3, 5, 5, 5, 5]
stage1:
  epochs: 1
  learning_rate: 0.0005
  init_weights: data/init/blazegaze_painted_ft.h5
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
  out_dir: data/runs/s0k3/tfjs  # a candidate: models_tfjs/ only if docs/training/s0k3/ says it ships
  notes: >-
    CPU run on 2 shared cores (December 24, twentieth session): the shipped model of December 24
    (synth_cpu_painted_ft.yaml) with stage 0's two depthwise kernels cut from 5x5 to their centre
    3x3, fine-tuned one epoch at rate 5e-4 on the same data (both photo identities and painted0-89),
    then MAML and the output correction as before. Issue #12: BlazeGaze <= 5 ms also in the
    machine's slow regime. Figures: docs/training/s0k3/.
