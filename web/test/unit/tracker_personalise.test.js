// On-device personalisation (GazeModel.adapt) follows the model card's procedure: from the shipped
// head, the card's SGD steps end at the head weights Python computed for the same samples
// (tests/blazegaze/fixtures/parity), and no tensor leaks over repeated embed/predict/adapt.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import * as tf from '@tensorflow/tfjs';
import { GazeModel, checkCard, faceOriginScale, poseVector } from '../../src/tracker/gaze_model.js';
import { calibrationKey, modelId } from '../../src/tracker/calibration_store.js';
import { diskModelHandler } from './golden.js';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..', '..');
const parity = path.join(root, 'tests', 'blazegaze', 'fixtures', 'parity');
const fixture = JSON.parse(fs.readFileSync(path.join(parity, 'fixture.json'), 'utf8'));

const diskHandler = (dir) => diskModelHandler(tf, dir);

const card = {
  name: 'parity fixture', format: 'webeyetrack-model-card/1', test_fixture: true,
  files: { encoder: 'encoder/model.json', head: 'head/model.json' },
  inputs: { patch: [128, 512, 3], head_pose: [12] }, embedding_dim: fixture.adaptation.embedding[0].length,
  adaptation: fixture.adaptation,
};

async function load() {
  await tf.setBackend('cpu');
  return GazeModel.load(tf, { card, encoder: diskHandler(path.join(parity, 'model', 'encoder')), head: diskHandler(path.join(parity, 'model', 'head')) });
}

function maxDiff(a, b) {
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

test('card checks and pose normalisation', () => {
  assert.equal(faceOriginScale(card), 50);
  assert.deepEqual(Array.from(poseVector([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [5, -10, 60], 50)), [1, 0, 0, 0, 1, 0, 0, 0, 1, 0.1, -0.2, 1.2].map(Math.fround));
  assert.throws(() => checkCard({ format: 'other' }), /not a BlazeGaze model card/);
  assert.throws(() => checkCard({ ...card, adaptation: { ...card.adaptation, optimizer: 'adam' } }), /only sgd/);
  const norm = card.adaptation.input_normalisation;
  for (const bad of [undefined, '50', 0, -1, Infinity]) {
    assert.throws(() => checkCard({ ...card, adaptation: { ...card.adaptation, input_normalisation: { ...norm, face_origin_scale_cm: bad } } }), /face-origin scale/);
  }
  // the prose sentence is documentation, not the contract: it alone gives no scale
  assert.throws(() => faceOriginScale({ adaptation: { input_normalisation: { head_pose: '[R (9), face_origin_cm / 50 (3)]' } } }), /face-origin scale/);
});

test('adapt() runs the card procedure and ends at the Python weights', async (t) => {
  const m = await load();
  assert.ok(maxDiff(m.initialHead.flatMap((w) => Array.from(w.data)), fixture.adaptation.start_weights.flat(Infinity)) < 1e-7);
  const a = fixture.adaptation;
  const samples = a.embedding.map((e, i) => ({ embedding: Float32Array.from(e), pose: Float32Array.from(a.head_pose[i]), target: a.target[i] }));
  assert.equal(m.personalised, false);
  const r = m.adapt(samples);
  t.diagnostic(`loss ${r.startLoss.toFixed(4)} -> ${r.finalLoss.toFixed(4)} in ${r.steps} steps, ${r.ms} ms`);
  assert.equal(m.personalised, true);
  assert.ok(Math.abs(r.startLoss - a.start_loss) < 1e-4);
  assert.ok(Math.abs(r.finalLoss - a.final_loss) < 1e-4, `${r.finalLoss} vs ${a.final_loss}`);
  const d = maxDiff(m.getHeadWeights().flatMap((w) => Array.from(w.data)), a.final_weights.flat(Infinity));
  assert.ok(d < 1e-5, `adapted weights differ from Python by ${d}`);
  const p = m.predict(samples[0].embedding, samples[0].pose);
  assert.ok(Math.abs(p[0] - a.final_pred[0][0]) < 1e-5 && Math.abs(p[1] - a.final_pred[0][1]) < 1e-5);
  // A second calibration starts again from the shipped head: same result.
  const r2 = m.adapt(samples);
  assert.ok(Math.abs(r2.finalLoss - r.finalLoss) < 1e-6);
  // Save/restore round trip of the head weights (what IndexedDB stores).
  const saved = structuredClone(m.getHeadWeights());
  m.resetHead();
  assert.equal(m.personalised, false);
  m.setHeadWeights(saved);
  assert.ok(maxDiff(m.getHeadWeights().flatMap((w) => Array.from(w.data)), a.final_weights.flat(Infinity)) < 1e-5);
  assert.throws(() => m.setHeadWeights(saved.slice(1)), /expected 6 arrays/);
  assert.throws(() => m.setHeadWeights(saved.map((w) => ({ ...w, shape: [1, w.data.length] }))), /shape/);
  const key = calibrationKey('alice', 'laptop-cam', modelId(card, saved));
  assert.match(key, /^alice\|laptop-cam\|parity fixture#head_dense_1\/kernel:/);
  assert.throws(() => calibrationKey('', 'x', 'm'), /userId/);
  m.dispose();
});

test('tensor count stays constant over embed / predict / adapt cycles', async () => {
  const m = await load();
  const a = fixture.adaptation;
  const samples = a.embedding.map((e, i) => ({ embedding: Float32Array.from(e), pose: Float32Array.from(a.head_pose[i]), target: a.target[i] }));
  const patch = new Uint8Array(128 * 512 * 3).map((_, i) => i % 251);
  const cycle = () => {
    const e = m.embed(patch);
    assert.equal(e.length, card.embedding_dim);
    m.predict(e, samples[0].pose);
    m.adapt(samples);
  };
  cycle();
  const before = tf.memory().numTensors;
  for (let i = 0; i < 5; i++) cycle();
  assert.equal(tf.memory().numTensors, before);
  m.dispose();
  assert.ok(tf.memory().numTensors < before, 'dispose frees the model weights');
  assert.throws(() => m.embed(new Uint8Array(10)), /expected/);
});
