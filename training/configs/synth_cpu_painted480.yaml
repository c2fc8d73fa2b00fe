# Candidate (twenty-fourth session, issue #13): the December 25 model (synth_cpu_more_painted.yaml)
# fine-tuned for one more epoch on 480 painted identities it has never seen (painted1240-1719), twice
# the last step's 240, with the same replay of the photo subjects. Each doubling of the painted
# identities has paid so far on new faces after the head moves (12 sessions: 5.06 -> 4.16 -> 2.88 cm,
# docs/training/painted_ft/ and more_painted/); this tests whether the next one still does. The rule
# that decides shipping is in docs/training/painted480/README.md, written before the candidate's figures.
#
# Data (data/ is git-ignored):
#   webeyetrack synth dataset --n 48000 --seed 23 --subjects 480 --identities painted1240-1719 --workers 2 \
#       --head-pose-method perspective --out data/synth/painted480
#   webeyetrack synth dataset --n 15000 --seed 22 --subjects 120 --workers 2 \
#       --head-pose-method perspective --out data/synth/photo_replay
# Stage 1 starts from the December 25 model's weights (more_painted), at half the recipe's rate:
#   mkdir -p data/init && git show 707c4cd:models_tfjs/blazegaze/keras/blazegaze.h5 > data/init/blazegaze_more_painted.h5
out_dir: data/runs/painted480
data:
  dirs: [data/synth/painted480, data/synth/photo_replay]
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
    CPU run on 2 shared cores (twenty-fourth session, candidate): the December 25 model
    (synth_cpu_more_painted.yaml, trained on both photos and 360 painted subjects) fine-tuned for
    one epoch at learning rate 5e-4 on 480 painted subjects of identities it had not seen
    (painted1240-1719) and the same replay of its photo subjects; MAML 1000 steps, the output
    correction as before. Rule and figures: docs/training/painted480/.
