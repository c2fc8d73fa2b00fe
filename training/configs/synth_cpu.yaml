# The BlazeGaze run that fits a shared 2-core CPU in about an hour: stage 1 for 2 epochs over every
# frame of the synthetic 50k set (stage 1 trains at about 27 frames/s there at batch 8), then MAML.
# Paper-size training (20 epochs) is synth.yaml.
out_dir: data/runs/synth_cpu  # data/ is git-ignored
data:
  dirs: [data/synth/shards]
stage1:
  epochs: 2
  max_val_samples: 1000
maml:
  steps: 1000
  # both support splits are meta-trained and compared; the one with the lower validation error
  # under the deployment protocol (calibrate with a still head, test after it moved) is shipped
  support_mode: best
  max_train_groups_per_subject: 12  # ~120 of each training subject's ~390 frames (embedding cost)
  inner_lr_sweep: [0.00001, 0.001, 0.01, 0.03, 0.1, 0.3]
eval:
  repeats: 3
export:
  out_dir: models_tfjs/blazegaze
  notes: >-
    CPU run on 2 shared cores (about 1 h): stage 1 for 2 epochs on the 32,917 training frames of the
    synthetic engine's 50k set, version synth-2 (84 subjects, variations of the two shipped
    identities with literature-spread kappa and eyeball size, screens of 13-27 in, labels on the
    62 x 40 cm virtual screen; 18 validation and 18 test subjects held out whole), MAML 1000 steps
    on 12 pose groups per training subject, both support splits meta-trained and the one with the
    lower validation error under the still-head protocol kept. Errors are on the 18 held-out
    subjects; personalisation gains little because the per-frame error (about 6 cm after 2 epochs)
    swamps the per-person bias (about 1.6 cm).
