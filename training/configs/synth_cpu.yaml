# The previous shipped model's BlazeGaze config (December 15 to 21), sized for a shared 2-core CPU
# (about 2 h): stage 1 for 5 epochs over every frame of the synthetic 50k set written with the "paper"
# head-pose method (about 20 min per epoch at batch 8), then MAML. The shipped model since December 22
# is synth_cpu_fast.yaml (docs/training/fast_layout/); this recipe's model is in git history
# (git show 0d6df34:models_tfjs/blazegaze/...).
# Paper-size training (20 epochs) is synth.yaml.
out_dir: data/runs/synth_cpu  # data/ is git-ignored
data:
  dirs: [data/synth/shards]
stage1:
  epochs: 5
  max_val_samples: 1000
maml:
  steps: 1000
  # both support splits are meta-trained and compared; the one with the lower validation error
  # under the deployment protocol (calibrate with a still head, test after it moved) is shipped
  support_mode: best
  max_train_groups_per_subject: 12  # ~120 of each training subject's ~390 frames (embedding cost)
  inner_lr_sweep: [0.00001, 0.001, 0.01, 0.03, 0.1, 0.3]
  # output correction after the head steps: chosen by benchmarks/calibration_correction.py on
  # sessions of faces outside every training set and benchmark (lowest mean still + moved error)
  correction_gain_ridge: 0.003
  correction_offset_ridge: 0.0
eval:
  repeats: 3
export:
  out_dir: data/runs/synth_cpu/tfjs  # the shipped folder is synth_cpu_fast.yaml's
  notes: >-
    CPU run on 2 shared cores (about 2 h): stage 1 for 5 epochs on the 32,917 training frames of the
    synthetic engine's 50k set, version synth-2 (84 subjects, variations of the two shipped
    identities with literature-spread kappa and eyeball size, screens of 13-27 in, labels on the
    62 x 40 cm virtual screen; 18 validation and 18 test subjects held out whole), MAML 1000 steps
    on 12 pose groups per training subject, both support splits meta-trained and the one with the
    lower validation error under the still-head protocol kept, then an output correction (gain
    ridge 0.003, offset ridge 0) chosen on synthetic sessions of 6 further faces. Frame-level
    errors are on the 18 held-out subjects: single calibration frames at one head pose cannot
    correct the per-frame error (about 6 cm, mostly tied to the head pose), so there the head
    steps gain nothing and the correction hurts; in sessions (9 dots of about 10 frames each) the
    correction takes the error from about 4.3 to 2.3 cm (benchmarks/calibration_correction.py).
