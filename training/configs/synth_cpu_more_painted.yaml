# Shipped December 25 (twenty-third session, issue #13; written as a candidate in the twenty-second): the December 24 model (synth_cpu_painted_ft.yaml)
# fine-tuned for one more epoch on 240 painted identities it has never seen, so that the variety of
# faces it has been trained on doubles again (painted0-89 -> + painted1000-1239), with a replay of the
# photo subjects it was trained on (same subject names, so the same people, new frames) so that it
# does not forget them. The nineteenth session's fine-tune with 120 painted subjects was the largest
# gain on new faces so far (docs/training/painted_ft/); its write-up names more painted identities as
# the next test. The rule that decides shipping is in docs/training/more_painted/README.md, written
# before the candidate's figures.
#
# Data (data/ is git-ignored):
#   webeyetrack synth dataset --n 24000 --seed 21 --subjects 240 --identities painted1000-1239 --workers 2 \
#       --head-pose-method perspective --out data/synth/painted240
#   webeyetrack synth dataset --n 15000 --seed 22 --subjects 120 --workers 2 \
#       --head-pose-method perspective --out data/synth/photo_replay
# Stage 1 starts from the December 24 model's weights (painted_ft), at half the recipe's rate:
#   mkdir -p data/init && git show c8c03e0:models_tfjs/blazegaze/keras/blazegaze.h5 > data/init/blazegaze_painted_ft.h5
out_dir: data/runs/more_painted
data:
  dirs: [data/synth/painted240, data/synth/photo_replay]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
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
  out_dir: models_tfjs/blazegaze
  notes: >-
    CPU run on 2 shared cores (December 25, twenty-third session): the December 24 model
    (synth_cpu_painted_ft.yaml, trained on both photos and 120 painted subjects) fine-tuned for one
    epoch at learning rate 5e-4 on 240 painted subjects of identities it had not seen
    (painted1000-1239) and a replay of its photo subjects (new frames of the same 120 photo
    subjects); MAML 1000 steps, the output correction as before (gain ridge 0.003, embedding
    readout ridge 8 with its variance floor). Against the December 24 model on the same rendered
    sessions (card correction, calibration / head still / head moved, cm): 12 sessions of faces
    built from neither photo 1.22 / 2.28 / 4.09 -> 1.30 / 2.12 / 2.88 (moved -30 %, better in 10
    of 12); 12 photo sessions 0.97 / 1.71 / 2.34 -> 1.07 / 1.67 / 2.19. Rule and figures:
    docs/training/more_painted/.
