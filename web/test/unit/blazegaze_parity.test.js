// BlazeGaze parity: the TF.js-converted model loaded in Node (@tensorflow/tfjs, cpu and wasm
// backends) gives the Keras outputs within 1e-4, and one on-device adaptation run (the model card's
// procedure: SGD on the gaze head, mean squared PoG error) ends at the Keras/Python head weights.
// Fixture: tests/blazegaze/fixtures/parity/ (regenerate with
// `.venv/bin/python tests/blazegaze/make_parity_fixture.py`).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import { diskModelHandler } from './golden.js';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..', '..');
const fixDir = path.join(root, 'tests', 'blazegaze', 'fixtures', 'parity');
const fixture = JSON.parse(fs.readFileSync(path.join(fixDir, 'fixture.json'), 'utf8'));
const require = createRequire(import.meta.url);
const wasmDir = path.dirname(require.resolve('@tensorflow/tfjs-backend-wasm/dist/tfjs-backend-wasm.wasm'));

/** Load a TF.js LayersModel from a directory on disk (model.json + weight shards). */
const loadFromDisk = (dir) => tf.loadLayersModel(diskModelHandler(tf, dir));

/** The fixture's patch formula, exactly as in make_parity_fixture.py. */
function patch(seed, h = 128, w = 512) {
  const a = new Float32Array(h * w * 3);
  let i = 0;
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) for (let c = 0; c < 3; c++) {
    a[i++] = ((y * 7 + x * 13 + c * 29 + seed * 31) % 256) / 255;
  }
  return a;
}

function maxAbsDiff(a, b) {
  const fa = a.flat(Infinity);
  const fb = b.flat(Infinity);
  assert.equal(fa.length, fb.length);
  let m = 0;
  for (let i = 0; i < fa.length; i++) m = Math.max(m, Math.abs(fa[i] - fb[i]));
  return m;
}

for (const backend of ['cpu', 'wasm']) {
  test(`BlazeGaze TF.js (${backend}) matches Keras within 1e-4`, async (t) => {
    if (backend === 'wasm') setWasmPaths(wasmDir + path.sep);
    assert.ok(await tf.setBackend(backend), `backend ${backend} did not start`);
    await tf.ready();
    const full = await loadFromDisk(path.join(fixDir, 'model'));
    const encoder = await loadFromDisk(path.join(fixDir, 'model', 'encoder'));
    const n = fixture.patch_seeds.length;
    const data = new Float32Array(n * 128 * 512 * 3);
    fixture.patch_seeds.forEach((s, i) => data.set(patch(s), i * 128 * 512 * 3));
    const x = tf.tensor4d(data, [n, 128, 512, 3]);
    const pose = tf.tensor2d(fixture.head_pose);
    const pog = full.predict([x, pose]).arraySync();
    const emb = encoder.predict(x).arraySync();
    const dPog = maxAbsDiff(pog, fixture.keras_pog);
    const dEmb = maxAbsDiff(emb, fixture.keras_embedding);
    t.diagnostic(`max |pog - keras| = ${dPog.toExponential(2)}, max |embedding - keras| = ${dEmb.toExponential(2)}`);
    assert.ok(dPog < 1e-4, `pog differs from Keras by ${dPog}`);
    assert.ok(dEmb < 1e-4, `embedding differs from Keras by ${dEmb}`);
    tf.dispose([x, pose]);
    full.dispose();
    encoder.dispose();
  });

  test(`BlazeGaze head adaptation in TF.js (${backend}) ends at the Python weights`, async (t) => {
    if (backend === 'wasm') setWasmPaths(wasmDir + path.sep);
    await tf.setBackend(backend);
    const a = fixture.adaptation;
    assert.equal(a.optimizer, 'sgd');
    const head = await loadFromDisk(path.join(fixDir, 'model', 'head'));
    const start = head.getWeights().map((w) => w.arraySync());
    assert.ok(maxAbsDiff(start, a.start_weights) < 1e-7, 'exported head weights differ from the fixture start');
    const emb = tf.tensor2d(a.embedding);
    const pose = tf.tensor2d(a.head_pose);
    const target = tf.tensor2d(a.target);
    const opt = tf.train.sgd(a.learning_rate);
    const lossFn = () => tf.tidy(() => {
      const pred = head.apply([emb, pose], { training: true });
      return tf.mean(tf.sum(tf.square(tf.sub(pred, target)), -1));
    });
    // The layer variables are tf.Variables; optimise them in place.
    const varList = head.trainableWeights.map((w) => w.read());
    for (let i = 0; i < a.steps; i++) opt.minimize(lossFn, false, varList);
    const final = head.getWeights().map((w) => w.arraySync());
    const dW = maxAbsDiff(final, a.final_weights);
    t.diagnostic(`max |adapted weight - python| = ${dW.toExponential(2)} after ${a.steps} SGD steps at ${a.learning_rate}`);
    assert.ok(dW < 1e-5, `adapted weights differ from Python by ${dW}`);
    const pred = head.predict([emb, pose]).arraySync();
    assert.ok(maxAbsDiff(pred, a.final_pred) < 1e-5, 'adapted predictions differ');
    const finalLoss = lossFn().dataSync()[0];
    assert.ok(Math.abs(finalLoss - a.final_loss) < 1e-5, `loss ${finalLoss} vs ${a.final_loss}`);
    assert.ok(finalLoss < a.start_loss, 'adaptation must lower the calibration loss');
    tf.dispose([emb, pose, target]);
    head.dispose();
  });
}

test('the shipped BlazeGaze (models_tfjs/blazegaze) loads and matches its model card', async (t) => {
  const dir = path.join(root, 'models_tfjs', 'blazegaze');
  if (!fs.existsSync(path.join(dir, 'model.json'))) {
    t.skip('no trained model shipped');
    return;
  }
  await tf.setBackend('cpu');
  const card = JSON.parse(fs.readFileSync(path.join(dir, 'model_card.json'), 'utf8'));
  const full = await loadFromDisk(dir);
  const head = await loadFromDisk(path.join(dir, 'head'));
  assert.deepEqual(full.inputs[0].shape.slice(1), card.inputs.patch);
  assert.deepEqual(full.inputs[1].shape.slice(1), card.inputs.head_pose);
  assert.equal(head.inputs[0].shape[1], card.embedding_dim);
  const names = head.trainableWeights.map((w) => w.name.split('/')[0]);
  for (const layer of card.adaptation.adapt_layers) assert.ok(names.includes(layer), `head lacks ${layer}`);
  assert.equal(full.countParams(), card.parameters.encoder_plus_head);
  const y = full.predict([tf.zeros([1, ...card.inputs.patch]), tf.zeros([1, ...card.inputs.head_pose])]).arraySync();
  assert.ok(y[0].every(Number.isFinite));
  full.dispose();
  head.dispose();
});
