# Identity generalisation (issue #13) on a shared 2-core CPU: three runs with one recipe, compared by
# `webeyetrack eval-compare` (docs/training/identity_split.md). Shorter than the shipped model's
# synth_cpu.yaml (5 epochs on the 50k set, ~2 h) so that all three fit in one sitting: the 30k set,
# stage 1 for 2 epochs, MAML 400 steps with a 3-rate sweep, eval on at most 120 frames per subject.
# The runs differ only in the split (see training/blazegaze/README.md, "Identity generalisation"):
#   today's split:   --set out_dir=data/runs/identity_cpu_split
#   one held out:    --set out_dir=data/runs/identity_cpu_no_<id> --set data.holdout_identities=[<id>]
# Figures from these runs are for comparing the splits, not the shipped model's accuracy.
out_dir: data/runs/identity_cpu_split  # data/ is git-ignored
data:
  dirs: [data/synth/shards30k]
stage1:
  epochs: 2
  max_val_samples: 600
maml:
  steps: 400
  support_mode: best
  max_train_groups_per_subject: 8
  inner_lr_sweep: [0.001, 0.01, 0.1]
eval:
  repeats: 2
  max_frames_per_subject: 120
export:
  out_dir: data/runs/identity_cpu_split/tfjs  # never the shipped model's folder
