# Candidate (twenty-fourth session, issue #13): the weights halfway between the December 25 model and
# its painted480 fine-tune (synth_cpu_painted480.yaml), with MAML and the card's correction run again
# on them; stage 1 runs for zero epochs, so it only loads the interpolated weights. Why and the rule:
# docs/training/painted480/README.md (written before this candidate existed).
#
# After the painted480 recipe's data and training:
#   python -m webeyetrack.training.blazegaze.interpolate --config training/configs/synth_cpu_painted480.yaml \
#       --a data/init/blazegaze_more_painted.h5 --b data/runs/painted480/stage1/best.h5 --alpha 0.5 \
#       --allow-missing dec_ --allow-missing reconstruction --out data/init/blazegaze_painted480_mid.h5
out_dir: data/runs/painted480_mid
data:
  dirs: [data/synth/painted480, data/synth/photo_replay]
model:
  stem_stride: 4
  stem_kernel: 4
  stage_strides: [1, 2, 2, 2, 1]
stage1:
  epochs: 0
  learning_rate: 0.0005
  init_weights: data/init/blazegaze_painted480_mid.h5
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
    CPU run on 2 shared cores (twenty-fourth session, candidate): the encoder and head halfway
    between the December 25 model and its one-epoch fine-tune on 480 new painted identities
    (synth_cpu_painted480.yaml), MAML and the output correction run again on it. Rule and
    figures: docs/training/painted480/.
