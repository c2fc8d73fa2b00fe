// The fused-op plan of the TF.js encoder (web/src/tracker/fused_encoder.js), which GazeModel.embed
// runs by default: same answers as the LayersModel's predict() and as Keras, no tensor left behind,
// and models it cannot plan are left to predict().
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import { fusedEncoder } from '../../src/tracker/fused_encoder.js';
import { GazeModel } from '../../src/tracker/gaze_model.js';
import { diskModelHandler, loadGolden, readRGB, REPO_ROOT } from './golden.js';

const require = createRequire(import.meta.url);
setWasmPaths(path.dirname(require.resolve('@tensorflow/tfjs-backend-wasm/dist/tfjs-backend-wasm.wasm')) + path.sep);
const MODEL_DIR = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');
const FIX_DIR = path.join(REPO_ROOT, 'tests', 'blazegaze', 'fixtures', 'parity');

function maxAbsDiff(a, b) {
  assert.equal(a.length, b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

/** The parity fixture's patch formula (make_parity_fixture.py). */
function fixturePatch(seed, h = 128, w = 512) {
  const a = new Float32Array(h * w * 3);
  let i = 0;
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) for (let c = 0; c < 3; c++) a[i++] = ((y * 7 + x * 13 + c * 29 + seed * 31) % 256) / 255;
  return a;
}

for (const backend of ['wasm', 'cpu']) {
  test(`fused encoder (${backend}) equals Keras on the parity fixture and predict() on the golden patches`, async (t) => {
    assert.ok(await tf.setBackend(backend));
    await tf.ready();
    // the fixture model against its Keras embeddings
    const fixture = JSON.parse(fs.readFileSync(path.join(FIX_DIR, 'fixture.json'), 'utf8'));
    const fixEnc = await tf.loadLayersModel(diskModelHandler(tf, path.join(FIX_DIR, 'model', 'encoder')));
    const fixPlan = fusedEncoder(tf, fixEnc);
    assert.equal(fixPlan.reason, null);
    const n = fixture.patch_seeds.length;
    const data = new Float32Array(n * 128 * 512 * 3);
    fixture.patch_seeds.forEach((s, i) => data.set(fixturePatch(s), i * 128 * 512 * 3));
    const x = tf.tensor4d(data, [n, 128, 512, 3]);
    const y = fixPlan.predict(x);
    const dKeras = maxAbsDiff(y.dataSync(), fixture.keras_embedding.flat());
    tf.dispose([x, y]);
    fixEnc.dispose();
    assert.ok(dKeras < 1e-4, `fused vs Keras ${dKeras}`);

    // the shipped encoder: fused plan vs the LayersModel on the golden eye patches
    const enc = await tf.loadLayersModel(diskModelHandler(tf, path.join(MODEL_DIR, 'encoder')));
    const plan = fusedEncoder(tf, enc);
    assert.equal(plan.reason, null);
    assert.ok(plan.steps > 30, `${plan.steps} steps`);
    let worst = 0;
    const before = tf.memory().numTensors;
    for (const c of loadGolden().cases) {
      const patch = readRGB(c.expected.patch_file, 512, 128).data;
      const [a, b] = tf.tidy(() => {
        const xi = tf.div(tf.tensor4d(Float32Array.from(patch), [1, 128, 512, 3]), 255);
        return [enc.predict(xi).dataSync(), plan.predict(xi).dataSync()];
      });
      worst = Math.max(worst, maxAbsDiff(a, b));
    }
    assert.equal(tf.memory().numTensors, before, 'no tensor left behind');
    enc.dispose();
    t.diagnostic(`max |fused - keras| ${dKeras.toExponential(2)} (fixture), max |fused - predict()| ${worst.toExponential(2)} (golden patches)`);
    assert.ok(worst < 1e-6, `fused vs predict() ${worst}`);
  });
}

test('GazeModel.embed runs the fused plan by default, predict() with fuseEncoder: false, same embeddings', async () => {
  await tf.setBackend('wasm');
  const card = JSON.parse(fs.readFileSync(path.join(MODEL_DIR, 'model_card.json'), 'utf8'));
  const load = (fuseEncoder) => GazeModel.load(tf, {
    card, encoderRuntime: 'tfjs', fuseEncoder,
    encoder: diskModelHandler(tf, path.join(MODEL_DIR, 'encoder')), head: diskModelHandler(tf, path.join(MODEL_DIR, 'head')),
  });
  const fused = await load(undefined);
  const layers = await load(false);
  assert.equal(fused.encoderGraph, 'fused');
  assert.equal(fused.encoderInfo.tfjsGraph, 'fused');
  assert.equal(layers.encoderGraph, 'layers');
  const patch = readRGB(loadGolden().cases[0].expected.patch_file, 512, 128).data;
  assert.ok(maxAbsDiff(fused.embed(patch), layers.embed(patch)) < 1e-6);
  fused.dispose();
  layers.dispose();
});

test('a model the plan does not cover is left to predict()', async () => {
  await tf.setBackend('cpu');
  const dense = tf.sequential({ layers: [tf.layers.dense({ inputShape: [4], units: 2 })] });
  const p = fusedEncoder(tf, dense);
  assert.equal(p.predict, null);
  assert.match(p.reason, /Dense layers are not planned/);
  dense.dispose();
  const inp = tf.input({ shape: [8, 8, 3] });
  const conv = tf.layers.conv2d({ filters: 2, kernelSize: 3, activation: 'sigmoid' }).apply(inp);
  const sig = tf.model({ inputs: inp, outputs: tf.layers.flatten().apply(conv) });
  assert.match(fusedEncoder(tf, sig).reason, /activation sigmoid/);
  sig.dispose();
});
