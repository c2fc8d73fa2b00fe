// The row-copy GatherV2 (web/src/landmarks/fast_gather.js) against the wasm backend's own Gather
// kernel: the same values on the shapes the attention mesh uses and on others, the fallback for
// what it does not take over, the index check, and the whole mesh model's outputs.

import assert from 'node:assert/strict';
import { existsSync } from 'node:fs';
import path from 'node:path';
import test from 'node:test';

import * as tf from '@tensorflow/tfjs';
import '@tensorflow/tfjs-backend-wasm';

import { castIntMatMuls, MESH_MODEL_FILE, MESH_OUTPUT_NODES } from '../../src/landmarks/cpu_landmarker.js';
import { installFastGather } from '../../src/landmarks/fast_gather.js';
import { loadFolded } from '../../src/landmarks/graph_fold.js';
import { diskModelHandler, REPO_ROOT } from './golden.js';

let original;
const useOriginal = () => { tf.unregisterKernel('GatherV2', 'wasm'); tf.registerKernel(original); };
const useFast = () => { useOriginal(); assert.equal(installFastGather(tf), true); };

test.before(async () => {
  assert.ok(await tf.setBackend('wasm'));
  await tf.ready();
  original = { ...tf.getKernel('GatherV2', 'wasm') };
});
test.after(() => useOriginal());

const CASES = [
  // [x shape, dtype, indices shape, axis, batchDims]
  [[2304, 32], 'float32', [256], 0, 0], // the mesh's bilinear taps
  [[1, 468, 3], 'float32', [71], 1, 0], // not axis 0: the backend's kernel
  [[10, 4, 3], 'int32', [2, 5], 0, 0],
  [[7], 'float32', [9], 0, 0],
  [[5, 3], 'bool', [4], 0, 0], // bool: the backend's kernel
];

test('row-copy GatherV2 gives the backend kernel\'s values', () => {
  let seed = 3;
  const rnd = () => (seed = (seed * 16807) % 2147483647) / 2147483647;
  for (const [shape, dtype, ishape, axis, batchDims] of CASES) {
    const n = shape.reduce((a, b) => a * b, 1);
    const vals = Array.from({ length: n }, () => (dtype === 'float32' ? rnd() * 10 - 5 : Math.floor(rnd() * 100)));
    const dim = shape[axis];
    const ni = ishape.reduce((a, b) => a * b, 1);
    const idx = Array.from({ length: ni }, () => Math.floor(rnd() * dim));
    const run = () => tf.tidy(() => {
      const x = dtype === 'bool' ? tf.tensor(vals.map((v) => v > 0), shape, 'bool') : tf.tensor(vals, shape, dtype);
      const out = tf.gather(x, tf.tensor(idx, ishape, 'int32'), axis, batchDims);
      return { shape: out.shape, data: Array.from(out.dataSync()) };
    });
    useOriginal();
    const want = run();
    useFast();
    const got = run();
    assert.deepEqual(got, want, `${JSON.stringify([shape, dtype, ishape, axis, batchDims])}`);
  }
});

test('row-copy GatherV2 refuses an index outside the axis; installing twice keeps one wrapper', () => {
  useFast();
  const f = tf.getKernel('GatherV2', 'wasm').kernelFunc;
  assert.equal(installFastGather(tf), true);
  assert.equal(tf.getKernel('GatherV2', 'wasm').kernelFunc, f);
  assert.throws(() => tf.tidy(() => tf.gather(tf.zeros([4, 2]), tf.tensor([1, 4], [2], 'int32'))), /index value 4 is not in \[0, 3\]/);
  assert.throws(() => tf.tidy(() => tf.gather(tf.zeros([4, 2]), tf.tensor([-1], [1], 'int32'))), /not in \[0, 3\]/);
});

const MODEL_DIR = path.join(REPO_ROOT, 'webeyetrack', 'assets', 'landmarks');
test('the attention mesh gives the same outputs with either kernel', { skip: !existsSync(path.join(MODEL_DIR, MESH_MODEL_FILE)) && 'run webeyetrack build-assets' }, async () => {
  const artifacts = await diskModelHandler(tf, MODEL_DIR, MESH_MODEL_FILE).load();
  castIntMatMuls(artifacts.modelTopology);
  const { model } = await loadFolded(tf, artifacts, [1, 192, 192, 3]);
  const nodes = Object.values(MESH_OUTPUT_NODES);
  const x = tf.randomUniform([1, 192, 192, 3], 0, 1, 'float32', 11);
  const run = () => tf.tidy(() => model.execute(x, nodes).map((t) => Array.from(t.dataSync())));
  useOriginal();
  const want = run();
  useFast();
  const got = run();
  assert.deepEqual(got, want);
  x.dispose();
  model.dispose();
});
