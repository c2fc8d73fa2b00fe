# Candidate (twenty-fifth session, issue #13): the painted480 candidate (synth_cpu_painted480.yaml)
# again, with one change: its 480 painted subjects are variation 1 of their identities, not
# variation 0. Variation 0 of an identity is the identity as it is (the default eyes: kappa 3.5 / 0.5
# deg, no per-eye kappa, eyeball 1.2 cm, iris 1.2 cm and brown, pupil 0.2 cm; no glasses), and 330 of
# the shipped model's 360 painted training subjects were a variation 0 (one subject per identity;
# only painted0-29 had a variation 1), so the model saw painted faces with glasses or with their
# own kappa, eyeball and iris only on 30 subjects, while the
# benchmarks' new faces (variations 2xx) have them; the three worst of the 12 new-face sessions
# after the head moves wear glasses. The rule that decides shipping is in
# docs/training/painted480v/README.md, written before the candidate's figures.
#
# Data (data/ is git-ignored):
#   webeyetrack synth dataset --n 48000 --seed 23 --subjects 480 --identities painted1240-1719 --first-variation 1 \
#       --workers 2 --head-pose-method perspective --out data/synth/painted480v
#   webeyetrack synth dataset --n 15000 --seed 22 --subjects 120 --workers 2 \
#       --head-pose-method perspective --out data/synth/photo_replay
# Stage 1 starts from the December 25 model's weights (more_painted), at half the recipe's rate:
#   mkdir -p data/init && git show 707c4cd:models_tfjs/blazegaze/keras/blazegaze.h5 > data/init/blazegaze_more_painted.h5
out_dir: data/runs/painted480v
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
    CPU run on 2 shared cores (twenty-fifth session, candidate): the December 25 model
    (synth_cpu_more_painted.yaml) fine-tuned for one epoch at learning rate 5e-4 on 480 painted
    subjects of identities it had not seen (painted1240-1719), each with its own sampled eyes
    (kappa, eyeball, iris) and glasses on 22 % of them (variation 1), and the same replay of its
    photo subjects; MAML 1000 steps, the output correction as before. Rule and figures:
    docs/training/painted480v/.
