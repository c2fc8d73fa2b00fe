# A short BlazeGaze run on the synthetic shards that fits about 25 minutes of a shared 2-core CPU
# (stage 1 runs at about 15 frames/s there). Paper-size training is synth.yaml.
out_dir: data/runs/synth_cpu  # data/ is git-ignored
data:
  dirs: [data/synth]
  max_per_subject: 60
stage1:
  epochs: 2
  max_val_samples: 400
maml:
  steps: 1000
  inner_lr_sweep: [0.00001, 0.001, 0.01, 0.1]
eval:
  repeats: 3
export:
  out_dir: models_tfjs/blazegaze
  notes: >-
    Short CPU run (2 shared cores): stage 1 for 2 epochs on 5,037 training frames (84 subjects, at
    most 60 frames each) of the first 10 complete shards of the synthetic engine's 50k set, which
    was still being generated; MAML 1000 steps. Errors are on 18 held-out synthetic subjects. With
    this little training the 5-step head adaptation barely changes the error (k = 0 to 9); a longer
    run (training/configs/synth.yaml) on the full set is expected to do much better.
