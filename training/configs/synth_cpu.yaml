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
