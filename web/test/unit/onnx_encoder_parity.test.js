// The onnxruntime-web encoder path of GazeModel (encoder/model.onnx of the shipped model, written by
// training/blazegaze/onnx_export.py) against the TF.js encoder (encoder/model.json, itself checked
// against Keras in blazegaze_parity.test.js) on the golden eye patches: same embeddings and, through
// the same head and the golden head poses, the same points of gaze. Also the runtime choice and the
// fallback to TF.js.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import * as ort from 'onnxruntime-web';
import { GazeModel, faceOriginScale, poseVector } from '../../src/tracker/gaze_model.js';
import { chooseEncoderRuntime } from '../../src/tracker/onnx_encoder.js';
import { diskModelHandler, loadGolden, readRGB, REPO_ROOT } from './golden.js';

const MODEL_DIR = path.join(REPO_ROOT, 'models_tfjs', 'blazegaze');
const card = JSON.parse(fs.readFileSync(path.join(MODEL_DIR, 'model_card.json'), 'utf8'));
const require = createRequire(import.meta.url);
setWasmPaths(path.dirname(require.resolve('@tensorflow/tfjs-backend-wasm/dist/tfjs-backend-wasm.wasm')) + path.sep);

function loadModel(extra) {
  return GazeModel.load(tf, {
    card,
    encoder: diskModelHandler(tf, path.join(MODEL_DIR, 'encoder')),
    head: diskModelHandler(tf, path.join(MODEL_DIR, 'head')),
    onnxModel: new Uint8Array(fs.readFileSync(path.join(MODEL_DIR, card.files.encoder_onnx))),
    ort,
    ...extra,
  });
}

function maxAbs(a) {
  let m = 0;
  for (const v of a) m = Math.max(m, Math.abs(v));
  return m;
}
function maxAbsDiff(a, b) {
  assert.equal(a.length, b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

test('the shipped model card names an ONNX encoder next to the TF.js one', () => {
  assert.equal(card.files.encoder_onnx, 'encoder/model.onnx');
  assert.ok(fs.statSync(path.join(MODEL_DIR, card.files.encoder_onnx)).size > 100000);
});

test('ONNX encoder (onnxruntime-web) gives the TF.js embeddings and points of gaze on the golden patches', async (t) => {
  assert.ok(await tf.setBackend('wasm'));
  await tf.ready();
  const model = await loadModel({ encoderRuntime: 'onnx' });
  try {
    assert.equal(model.encoderInfo.runtime, 'onnx', model.encoderInfo.reason);
    assert.ok(model.onnxEncoder, 'the onnx path is active');
    const golden = loadGolden();
    const scale = faceOriginScale(card);
    let worstEmb = 0;
    let worstPog = 0;
    for (const c of golden.cases) {
      const e = c.expected;
      const patch = readRGB(e.patch_file, 512, 128).data;
      const viaTf = model.embed(patch);
      const viaOnnx = await model.embedAsync(patch);
      assert.equal(viaOnnx.length, card.embedding_dim);
      const dEmb = maxAbsDiff(viaOnnx, viaTf);
      // a real embedding, not zeros: the comparison means something
      assert.ok(maxAbs(viaTf) > 1e-3, `${c.name}: TF.js embedding is all but zero`);
      assert.ok(dEmb < 1e-5, `${c.name}: max |onnx - tfjs| embedding = ${dEmb}`);
      const pose = poseVector(e.R, e.face_origin_cm, scale);
      const pTf = model.predict(viaTf, pose);
      const pOnnx = model.predict(viaOnnx, pose);
      const dPog = maxAbsDiff(pOnnx, pTf);
      assert.ok(dPog < 1e-5, `${c.name}: max |onnx - tfjs| PoG = ${dPog}`);
      worstEmb = Math.max(worstEmb, dEmb);
      worstPog = Math.max(worstPog, dPog);
    }
    t.diagnostic(`${golden.cases.length} golden patches: max |embedding diff| ${worstEmb.toExponential(2)}, max |PoG diff| ${worstPog.toExponential(2)} (normalised)`);
    // a patch of the wrong size is refused, as by the TF.js path
    await assert.rejects(model.embedAsync(new Uint8Array(10)), /expected 196608/);
  } finally {
    model.dispose();
  }
});

test('encoder runtime choice: auto uses onnx only with threads that have a core to run on', () => {
  const auto = (o) => chooseEncoderRuntime({ hasOnnxModel: true, ...o });
  assert.equal(auto({ crossOriginIsolated: false, hardwareConcurrency: 16 }).runtime, 'tfjs');
  assert.equal(auto({ crossOriginIsolated: true, hardwareConcurrency: 2 }).runtime, 'tfjs');
  // 4 cores: the page and the mesh's two threads leave none for a second encoder thread
  assert.equal(auto({ crossOriginIsolated: true, hardwareConcurrency: 4 }).runtime, 'tfjs');
  assert.deepEqual(
    [auto({ crossOriginIsolated: true, hardwareConcurrency: 6 }).runtime, auto({ crossOriginIsolated: true, hardwareConcurrency: 6 }).threads],
    ['onnx', 2]);
  assert.equal(auto({ crossOriginIsolated: true, hardwareConcurrency: 8 }).threads, 3);
  assert.equal(auto({ crossOriginIsolated: true, hardwareConcurrency: 32 }).threads, 4);
  assert.equal(auto({ crossOriginIsolated: true, hardwareConcurrency: 8, hasOnnxModel: false }).runtime, 'tfjs');
  // explicit onnx without isolation: one thread
  assert.deepEqual(
    { ...chooseEncoderRuntime({ requested: 'onnx', hasOnnxModel: true, crossOriginIsolated: false, hardwareConcurrency: 8 }), reason: null },
    { runtime: 'onnx', threads: 1, reason: null });
  assert.throws(() => chooseEncoderRuntime({ requested: 'onnx', hasOnnxModel: false }), /files\.encoder_onnx/);
  assert.throws(() => chooseEncoderRuntime({ requested: 'webgpu', hasOnnxModel: true }), /must be "auto", "tfjs" or "onnx"/);
  assert.equal(chooseEncoderRuntime({ requested: 'tfjs', hasOnnxModel: true, crossOriginIsolated: true, hardwareConcurrency: 8 }).runtime, 'tfjs');
});

test('auto falls back to the TF.js encoder when onnxruntime cannot start; explicit onnx fails loudly', async () => {
  await tf.setBackend('wasm');
  const before = tf.memory().numTensors;
  const broken = { env: { wasm: {} }, InferenceSession: { create: async () => { throw new Error('no wasm here'); } } };
  const model = await loadModel({ encoderRuntime: 'auto', crossOriginIsolated: true, hardwareConcurrency: 8, ort: broken });
  try {
    assert.equal(model.encoderInfo.runtime, 'tfjs');
    assert.match(model.encoderInfo.reason, /did not start \(no wasm here\)/);
    assert.equal(model.onnxEncoder, null);
    const patch = new Uint8Array(128 * 512 * 3).fill(128);
    assert.deepEqual(Array.from(await model.embedAsync(patch)), Array.from(model.embed(patch)));
  } finally {
    model.dispose();
  }
  await assert.rejects(loadModel({ encoderRuntime: 'onnx', ort: broken }), /ONNX encoder did not start: no wasm here/);
  assert.equal(tf.memory().numTensors, before, 'no TF.js tensors left behind');
  // without isolation auto stays on TF.js and never touches onnxruntime
  const plain = await loadModel({ encoderRuntime: 'auto', crossOriginIsolated: false, hardwareConcurrency: 8, ort: broken });
  assert.equal(plain.encoderInfo.runtime, 'tfjs');
  assert.match(plain.encoderInfo.reason, /not cross-origin isolated/);
  plain.dispose();
});
