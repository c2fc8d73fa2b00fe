# Candidate (twenty-sixth session, issue #13): the shipped December 25 model fine-tuned for one more
# epoch on its own data (painted240 + photo_replay, synth_cpu_more_painted.yaml) at half that
# recipe's rate, with random spectacle frames drawn on half of the training patches
# (stage1.frames_prob 0.5, training/blazegaze/occluders.py). The frames480v candidate, on new data,
# was no better over 24 new-face sessions (docs/training/frames480v/); every fine-tune on new
# painted data so far has changed the error after the head moves both ways by session. This one
# keeps the data the shipped model was trained on, so what changes is the frames. The rule that
# decides shipping is in docs/training/frames480v/README.md ("Third candidate"), written before its
# figures.
#
# Data: as synth_cpu_more_painted.yaml. Stage 1 starts from the December 25 model's weights:
#   mkdir -p data/init && git show 707c4cd:models_tfjs/blazegaze/keras/blazegaze.h5 > data/init/blazegaze_more_painted.h5
out_dir: data/runs/frames_ft
data:
  dirs: [data/synth/painted240, data/synth/photo_replay]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
stage1:
  epochs: 1
  learning_rate: 0.00025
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
    (synth_cpu_more_painted.yaml) fine-tuned for one more epoch at learning rate 2.5e-4 on its own
    data (240 painted subjects of painted1000-1239 and the photo replay) with random spectacle
    frames drawn on half of the training patches (the reconstruction target without them); MAML
    1000 steps, the output correction as before. Rule and figures: docs/training/frames480v/.
