// The head input of a model that takes the landmark eye features (model.eye_features, issue #13):
// the card's normalisation is checked as Python's eye_feature_norm() checks it, and poseVector /
// GazeModel.headInput append (value - mean) / std after the 12 pose values, as pose_vector() does.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { EYE_FEATURE_NAMES } from '../../src/geometry/frame.js';
import { eyeFeatureNorm, poseVector } from '../../src/tracker/gaze_model.js';

const card = () => ({
  inputs: { head_pose: [18] },
  adaptation: { input_normalisation: { eye_features: { names: [...EYE_FEATURE_NAMES], mean: [0.1, -0.2, 0.3, 0, 0.25, 0.3], std: [0.5, 0.25, 2, 1, 0.05, 0.1] } } },
});

test('eyeFeatureNorm reads a good card and refuses bad ones', () => {
  const n = eyeFeatureNorm(card());
  assert.deepEqual([...n.std], [0.5, 0.25, 2, 1, 0.05, 0.1].map(Math.fround));
  assert.equal(eyeFeatureNorm({ inputs: { head_pose: [12] } }), null);
  assert.throws(() => eyeFeatureNorm({ inputs: { head_pose: [18] } }), /18 wide but/);
  const names = card(); names.adaptation.input_normalisation.eye_features.names.reverse();
  assert.throws(() => eyeFeatureNorm(names), /names/);
  const std = card(); std.adaptation.input_normalisation.eye_features.std[2] = 0;
  assert.throws(() => eyeFeatureNorm(std), /std/);
  const width = card(); width.inputs.head_pose = [12];
  assert.throws(() => eyeFeatureNorm(width), /12 wide/);
  const short = card(); short.adaptation.input_normalisation.eye_features.mean.pop();
  assert.throws(() => eyeFeatureNorm(short), /a mean and a std per feature/);
});

test('poseVector appends the standardised eye features after the pose', () => {
  const R = [[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]];
  const origin = [2, -3, 55];
  const base = poseVector(R, origin, 50);
  assert.equal(base.length, 12);
  const norm = eyeFeatureNorm(card());
  const eye = [0.6, 0.3, -1.7, 2, 0.3, 0.1];
  const x = poseVector(R, origin, 50, eye, norm);
  assert.equal(x.length, 18);
  assert.deepEqual([...x.slice(0, 12)], [...base]);
  const want = [1, 2, -1, 2, 1, -2];
  for (let i = 0; i < 6; i++) assert.ok(Math.abs(x[12 + i] - want[i]) < 1e-5, `feature ${i}: ${x[12 + i]} vs ${want[i]}`);
  assert.throws(() => poseVector(R, origin, 50, null, norm), /eye features/);
});

test('cardHeadPoseMethod: the card says which head-pose method made the inputs (default paper)', async () => {
  const { cardHeadPoseMethod } = await import('../../src/tracker/gaze_model.js');
  assert.equal(cardHeadPoseMethod({}), 'paper');
  assert.equal(cardHeadPoseMethod({ geometry: { head_pose_method: 'perspective' } }), 'perspective');
  assert.throws(() => cardHeadPoseMethod({ geometry: { head_pose_method: 'solvepnp' } }), /head_pose_method/);
});
