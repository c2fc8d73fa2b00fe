// The plain-JS head (web/src/tracker/head_plan.js), which GazeModel.predict runs by default: the
// same answers as the LayersModel's predict() on the shipped head and after personalisation, a new
// plan whenever the head's weights change, and heads it cannot plan are left to predict().
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import * as tf from '@tensorflow/tfjs';
import { headPlan } from '../../src/tracker/head_plan.js';
import { GazeModel } from '../../src/tracker/gaze_model.js';
import { diskModelHandler, REPO_ROOT } from './golden.js';

const MODEL_DIR = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');
const card = JSON.parse(fs.readFileSync(path.join(MODEL_DIR, 'model_card.json'), 'utf8'));

function inputs(seed, embDim, poseDim) {
  let s = seed;
  const rnd = () => (s = (s * 16807) % 2147483647) / 2147483647;
  return [Float32Array.from({ length: embDim }, () => rnd() * 2 - 0.5), Float32Array.from({ length: poseDim }, () => rnd() * 2 - 1)];
}

const layersPredict = (head, e, p) => tf.tidy(() => Array.from(head.predict([tf.tensor2d(e, [1, e.length]), tf.tensor2d(p, [1, p.length])]).dataSync()));

async function load(planHead) {
  return GazeModel.load(tf, {
    card, planHead, encoderRuntime: 'tfjs',
    encoder: diskModelHandler(tf, path.join(MODEL_DIR, 'encoder')), head: diskModelHandler(tf, path.join(MODEL_DIR, 'head')),
  });
}

test('plain-JS head equals the shipped head\'s predict()', async () => {
  await tf.setBackend('cpu');
  const head = await tf.loadLayersModel(diskModelHandler(tf, path.join(MODEL_DIR, 'head')));
  const { plan, reason } = headPlan(head);
  assert.equal(reason, null);
  const [embDim, poseDim] = head.inputs.map((t) => t.shape[1]);
  let worst = 0;
  for (let k = 1; k <= 40; k++) {
    const [e, p] = inputs(k, embDim, poseDim);
    const want = layersPredict(head, e, p);
    const got = plan.predict(e, p);
    worst = Math.max(worst, ...got.map((v, i) => Math.abs(v - want[i]) / Math.max(1, Math.abs(want[i]))));
  }
  assert.ok(worst < 1e-5, `max relative difference ${worst}`);
  assert.throws(() => plan.predict(new Float32Array(3), new Float32Array(poseDim)), RangeError);
  head.dispose();
});

test('GazeModel.predict runs the plan, and plans again after adapt and setHeadWeights', async () => {
  await tf.setBackend('cpu');
  const [withPlan, without] = [await load(true), await load(false)];
  const embDim = card.embedding_dim, poseDim = card.inputs.head_pose[0];
  const check = (label) => {
    for (let k = 1; k <= 10; k++) {
      const [e, p] = inputs(100 + k, embDim, poseDim);
      const a = withPlan.predict(e, p), b = without.predict(e, p);
      for (let i = 0; i < 2; i++) assert.ok(Math.abs(a[i] - b[i]) < 1e-5 * Math.max(1, Math.abs(b[i])), `${label}: ${a} vs ${b}`);
    }
  };
  check('shipped head');
  assert.equal(withPlan.headRuntime.runtime, 'js');
  assert.equal(without.headRuntime.runtime, 'layers');
  const samples = Array.from({ length: 18 }, (_, k) => {
    const [embedding, pose] = inputs(200 + k, embDim, poseDim);
    return { embedding, pose, target: [((k % 3) - 1) * 0.3, (Math.floor(k / 6) - 1) * 0.3] };
  });
  const before = withPlan.predict(...inputs(7, embDim, poseDim));
  withPlan.adapt(samples);
  without.adapt(samples);
  const after = withPlan.predict(...inputs(7, embDim, poseDim));
  assert.notDeepEqual(after, before, 'adaptation changed the answers');
  check('adapted head');
  withPlan.resetHead();
  without.resetHead();
  check('reset head');
  assert.deepEqual(withPlan.predict(...inputs(7, embDim, poseDim)), before);
  withPlan.dispose();
  without.dispose();
});

test('a head of another shape is left to predict()', async () => {
  await tf.setBackend('cpu');
  const a = tf.input({ shape: [4] }), b = tf.input({ shape: [2] });
  const x = tf.layers.concatenate().apply([a, b]);
  const y = tf.layers.dense({ units: 2, activation: 'tanh' }).apply(tf.layers.dense({ units: 3 }).apply(x));
  const m = tf.model({ inputs: [a, b], outputs: y });
  const { plan, reason } = headPlan(m);
  assert.equal(plan, null);
  assert.match(reason, /activation tanh/);
  const a2 = tf.input({ shape: [4] }), b2 = tf.input({ shape: [2] });
  const x2 = tf.layers.concatenate().apply([a2, b2]);
  const bn = tf.model({ inputs: [a2, b2], outputs: tf.layers.dense({ units: 2 }).apply(tf.layers.batchNormalization().apply(x2)) });
  assert.match(headPlan(bn).reason, /BatchNormalization layers are not planned/);
  m.dispose();
  bn.dispose();
});
