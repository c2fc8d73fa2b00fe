# Candidate (twenty-sixth session, issue #13): the painted480v candidate (synth_cpu_painted480v.yaml)
# again, with one change: random spectacle frames (rims, bridge, temple arms, lens tint) drawn on half
# of the training patches, a new frame on every patch (stage1.frames_prob 0.5,
# training/blazegaze/occluders.py), with the reconstruction target left without them. On the
# twenty-fifth session's renders, the three new faces that wear glasses hold most of the error after
# the head moves, and training on painted subjects that wear glasses (painted480v) made them worse:
# a subject's frames move with the head, so a model can use them. Frames drawn afresh on every patch
# carry neither gaze nor head pose. The rule that decides shipping is in
# docs/training/frames480v/README.md, written before the candidate's figures.
#
# Data (data/ is git-ignored), the same as painted480v's:
#   webeyetrack synth dataset --n 48000 --seed 23 --subjects 480 --identities painted1240-1719 --first-variation 1 \
#       --workers 2 --head-pose-method perspective --out data/synth/painted480v
#   webeyetrack synth dataset --n 15000 --seed 22 --subjects 120 --workers 2 \
#       --head-pose-method perspective --out data/synth/photo_replay
# Stage 1 starts from the December 25 model's weights (more_painted), at half the recipe's rate:
#   mkdir -p data/init && git show 707c4cd:models_tfjs/blazegaze/keras/blazegaze.h5 > data/init/blazegaze_more_painted.h5
out_dir: data/runs/frames480v
data:
  dirs: [data/synth/painted480v, data/synth/photo_replay]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
stage1:
  epochs: 1
  learning_rate: 0.0005
  init_weights: data/init/blazegaze_more_painted.h5
  max_val_samples: 1000
  colour_gain: 0.25
  saturation: 0.6
  gamma: 0.4
  blur_prob: 0.3
  frames_prob: 0.5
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
    CPU run on 2 shared cores (twenty-sixth session, candidate): the December 25 model
    (synth_cpu_more_painted.yaml) fine-tuned for one epoch at learning rate 5e-4 on 480 painted
    subjects of identities it had not seen (painted1240-1719, variation 1: their own eyes, glasses
    on 22 %) and the replay of its photo subjects, with random spectacle frames drawn on half of
    the training patches (a new frame on every patch; the reconstruction target without them);
    MAML 1000 steps, the output correction as before. Rule and figures: docs/training/frames480v/.
