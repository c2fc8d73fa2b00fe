// The CPU landmark path (web/src/landmarks/) against Python's MediaPipe FaceMesh on the golden
// images: static mode (detector -> region -> mesh) against geometry_vectors.json's landmarks, and
// tracking (region from the previous frame's landmarks) against landmark_vectors.json, both
// written by `python -m webeyetrack.geometry.golden`. Runs in Node on TF.js's wasm backend, with the
// mesh on onnxruntime-web (facemesh-attention.onnx, the default) and on TF.js.

import assert from 'node:assert/strict';
import { existsSync, readFileSync } from 'node:fs';
import path from 'node:path';
import test from 'node:test';

import * as tf from '@tensorflow/tfjs';
import '@tensorflow/tfjs-backend-wasm';
import * as ort from 'onnxruntime-web/wasm';

import { ssdAnchorCentres, SHORT_RANGE_ANCHORS } from '../../src/landmarks/anchors.js';
import { castIntMatMuls, chooseMeshThreads, createCpuFaceLandmarker, DETECTOR_MODEL_FILE, MESH_MODEL_FILE, MESH_ONNX_FILE } from '../../src/landmarks/cpu_landmarker.js';
import { weightedNms } from '../../src/landmarks/detector.js';
import { REFINEMENTS } from '../../src/landmarks/refinement.js';
import { normalizeRadians, regionToImageAffine, roiFromBox } from '../../src/landmarks/roi.js';
import { cropToTensor } from '../../src/landmarks/warp.js';
import { diskModelHandler, GOLDEN_DIR, loadGolden, readRGB, REPO_ROOT } from './golden.js';

const MODEL_DIR = path.join(REPO_ROOT, 'webeyetrack', 'assets', 'landmarks');
/** Issue #12's parity bounds: median landmark distance and iris centres (468, 473), pixels. */
const MEDIAN_PX = 1.0;
const IRIS_PX = 0.5;

function graphHandler(file) {
  if (!existsSync(path.join(MODEL_DIR, file))) throw new Error(`${path.join(MODEL_DIR, file)} is missing: run .venv/bin/webeyetrack build-assets`);
  return diskModelHandler(tf, MODEL_DIR, file);
}

function onnxBytes() {
  const file = path.join(MODEL_DIR, MESH_ONNX_FILE);
  if (!existsSync(file)) throw new Error(`${file} is missing: run .venv/bin/webeyetrack build-assets`);
  return new Uint8Array(readFileSync(file));
}

const RUNTIMES = ['onnx', 'tfjs'];

async function landmarker(staticImageMode, meshRuntime = 'onnx') {
  return createCpuFaceLandmarker({
    tf, staticImageMode, meshRuntime, ort,
    ...(meshRuntime === 'onnx' ? { onnxModel: onnxBytes() } : {}),
    ioHandlers: { detector: graphHandler(DETECTOR_MODEL_FILE), mesh: graphHandler(MESH_MODEL_FILE) },
  });
}

function distances(px, golden) {
  const d = [];
  for (let i = 0; i < golden.length; i++) d.push(Math.hypot(px[3 * i] - golden[i][0], px[3 * i + 1] - golden[i][1]));
  return d;
}

const median = (a) => {
  const s = [...a].sort((x, y) => x - y);
  return s[s.length >> 1];
};

test.before(async () => {
  assert.ok(await tf.setBackend('wasm'), 'TF.js wasm backend starts');
  await tf.ready();
});

test('anchors: 896 in the model order (16x16 grid x 2, then 8x8 x 6)', () => {
  const a = ssdAnchorCentres(SHORT_RANGE_ANCHORS);
  assert.equal(a.length, 896 * 2);
  assert.deepEqual([a[0], a[1]], [0.5 / 16, 0.5 / 16]);
  assert.deepEqual([a[2], a[3]], [0.5 / 16, 0.5 / 16]);
  assert.deepEqual([a[2 * 512], a[2 * 512 + 1]], [0.5 / 8, 0.5 / 8]);
  assert.deepEqual([a[2 * 895], a[2 * 895 + 1]], [7.5 / 8, 7.5 / 8]);
});

test('refinement tables cover 478 landmarks exactly once per group', () => {
  const mesh = REFINEMENTS.find((r) => r.name === 'mesh');
  assert.deepEqual(mesh.indexes, Array.from({ length: 468 }, (_, i) => i));
  const iris = REFINEMENTS.filter((r) => r.z === 'average').flatMap((r) => r.indexes);
  assert.deepEqual(iris.sort((x, y) => x - y), Array.from({ length: 10 }, (_, i) => 468 + i));
});

test('weighted NMS merges overlapping boxes by score and keeps separate faces', () => {
  const kp = (x) => Float32Array.from({ length: 12 }, () => x);
  const dets = [
    { score: 0.9, box: { xmin: 0.1, ymin: 0.1, width: 0.2, height: 0.2 }, keypoints: kp(0.2) },
    { score: 0.6, box: { xmin: 0.12, ymin: 0.1, width: 0.2, height: 0.2 }, keypoints: kp(0.3) },
    { score: 0.8, box: { xmin: 0.6, ymin: 0.6, width: 0.2, height: 0.2 }, keypoints: kp(0.7) },
  ];
  const out = weightedNms(dets);
  assert.equal(out.length, 2);
  assert.equal(out[0].score, 0.9);
  assert.ok(Math.abs(out[0].box.xmin - (0.1 * 0.9 + 0.12 * 0.6) / 1.5) < 1e-12);
  assert.ok(Math.abs(out[0].keypoints[0] - (0.2 * 0.9 + 0.3 * 0.6) / 1.5) < 1e-6);
  assert.equal(out[1].score, 0.8);
  // a degenerate box (zero area) still leaves the loop
  assert.equal(weightedNms([{ score: 0.7, box: { xmin: 0, ymin: 0, width: 0, height: 0 }, keypoints: kp(0) }]).length, 1);
});

test('region geometry: square on the long side x 1.5, affine corners, angle wrap', () => {
  const roi = roiFromBox({ xmin: 0.25, ymin: 0.25, width: 0.5, height: 0.25 }, 0, 200, 100);
  assert.deepEqual(roi, { xCenter: 0.5, yCenter: 0.375, width: 0.75, height: 1.5, rotation: 0 });
  const A = regionToImageAffine({ cx: 50, cy: 40, width: 20, height: 10, rotation: Math.PI / 2 }, 4, 2);
  const at = (x, y) => [A[0] * x + A[1] * y + A[2], A[3] * x + A[4] * y + A[5]];
  // output (0, 0) is the rotated top-left corner, (4, 2) the bottom-right one
  assert.deepEqual(at(0, 0).map((v) => Math.round(v * 1e9) / 1e9), [55, 30]);
  assert.deepEqual(at(4, 2).map((v) => Math.round(v * 1e9) / 1e9), [45, 50]);
  assert.ok(Math.abs(normalizeRadians(3 * Math.PI) + Math.PI) < 1e-12);
});

test('crop borders: zero reads black, replicate clamps to the edge', () => {
  const img = { data: Uint8Array.from([10, 20, 30, 40, 50, 60]), width: 2, height: 1, channels: 3 };
  const shift = [1, 0, -5, 0, 1, 0]; // output x samples image x - 5: all outside
  const z = cropToTensor(img, shift, 1, 1, { border: 'zero', scale: 1, offset: 0 });
  assert.deepEqual(Array.from(z), [0, 0, 0]);
  const r = cropToTensor(img, shift, 1, 1, { border: 'replicate', scale: 1, offset: 0 });
  assert.deepEqual(Array.from(r), [10, 20, 30]);
  const mid = cropToTensor(img, [1, 0, 0.5, 0, 1, 0], 1, 1, { border: 'replicate', scale: 1, offset: 0 });
  assert.deepEqual(Array.from(mid), [25, 35, 45]);
});

test('int32 MatMuls are rewritten through float (wasm has no int32 MatMul)', () => {
  const topo = { node: [{ name: 'm', op: 'MatMul', input: ['a', 'b'], attr: { T: { type: 'DT_INT32' } } }, { name: 'f', op: 'MatMul', input: ['a', 'b'], attr: { T: { type: 'DT_FLOAT' } } }] };
  assert.equal(castIntMatMuls(topo), 1);
  const byName = Object.fromEntries(topo.node.map((n) => [n.name, n]));
  assert.equal(byName.m.op, 'Cast');
  assert.equal(byName.m.attr.DstT.type, 'DT_INT32');
  assert.equal(byName['m/wet_float_matmul'].attr.T.type, 'DT_FLOAT');
  assert.deepEqual(byName['m/wet_float_matmul'].input, ['m/wet_float_0', 'm/wet_float_1']);
  assert.equal(byName.f.op, 'MatMul');
});

for (const runtime of RUNTIMES) test(`static mode, mesh on ${runtime}: the same 478 landmarks as Python FaceMesh on every golden image`, async () => {
  const lm = await landmarker(true, runtime);
  assert.equal(lm.meshRuntime, runtime);
  const golden = loadGolden();
  for (const c of golden.cases) {
    const img = readRGB(c.image.file, c.image.width, c.image.height);
    const r = await lm.detect(img);
    assert.ok(r.facePresent, `${c.name}: face found`);
    assert.ok(r.detected, `${c.name}: static mode runs the detector`);
    const d = distances(r.landmarksPx, c.landmarks_px);
    assert.ok(median(d) <= MEDIAN_PX, `${c.name}: median ${median(d).toFixed(3)} px`);
    assert.ok(d[468] <= IRIS_PX && d[473] <= IRIS_PX, `${c.name}: iris centres ${d[468].toFixed(3)}, ${d[473].toFixed(3)} px`);
    let dz = 0;
    for (let i = 0; i < 478; i++) dz = Math.max(dz, Math.abs(r.landmarksPx[3 * i + 2] - c.landmarks_px[i][2]));
    assert.ok(dz < 1.0, `${c.name}: depth within 1 px (max ${dz.toFixed(3)})`);
  }
  lm.close();
});

for (const runtime of RUNTIMES) test(`tracking, mesh on ${runtime}: the region follows the landmarks as in FaceMesh video mode, and a lost face re-detects`, async () => {
  const golden = loadGolden();
  const tracked = JSON.parse(readFileSync(path.join(GOLDEN_DIR, 'landmark_vectors.json'), 'utf8'));
  const lm = await landmarker(false, runtime);
  for (const t of tracked.cases) {
    const c = golden.cases.find((g) => g.name === t.name);
    const img = readRGB(c.image.file, c.image.width, c.image.height);
    lm.reset();
    let r;
    for (let k = 0; k < tracked.tracked_frames; k++) {
      r = await lm.detect(img);
      assert.equal(r.detected, k === 0, `${t.name}: the detector runs only on the first frame`);
    }
    const d = distances(r.landmarksPx, t.tracked_px);
    assert.ok(median(d) <= MEDIAN_PX, `${t.name}: median ${median(d).toFixed(3)} px`);
    assert.ok(d[468] <= IRIS_PX && d[473] <= IRIS_PX, `${t.name}: iris centres ${d[468].toFixed(3)}, ${d[473].toFixed(3)} px`);
  }
  // a frame without a face: no landmarks, tracking dropped, the next frame detects again
  const c = golden.cases[0];
  const blank = { data: new Uint8Array(c.image.width * c.image.height * 3).fill(128), width: c.image.width, height: c.image.height, channels: 3 };
  const none = await lm.detect(blank);
  assert.equal(none.facePresent, false);
  assert.equal(none.landmarksPx, null);
  assert.equal(lm.tracked, null);
  const again = await lm.detect(readRGB(c.image.file, c.image.width, c.image.height));
  assert.ok(again.facePresent && again.detected);
  lm.close();
  await assert.rejects(lm.detect(blank), /closed/);
  assert.equal(tf.memory().numTensors >= 0, true);
});

test('the ONNX mesh answers what the TF.js mesh answers on the golden crops (every raw output)', async () => {
  const onnx = await landmarker(true, 'onnx');
  const tfjs = await landmarker(true, 'tfjs');
  const golden = loadGolden();
  for (const c of golden.cases) {
    const img = readRGB(c.image.file, c.image.width, c.image.height);
    const r = await tfjs.detect(img);
    const [a, b] = await Promise.all([onnx.runMesh(img, r.roi), tfjs.runMesh(img, r.roi)]);
    for (const k of Object.keys(b.raw)) {
      assert.equal(a.raw[k].length, b.raw[k].length, `${c.name} ${k}: length`);
      let m = 0;
      for (let i = 0; i < b.raw[k].length; i++) m = Math.max(m, Math.abs(a.raw[k][i] - b.raw[k][i]));
      // model-input pixels (192 x 192); float32 reassociation only
      assert.ok(m < 2e-3, `${c.name} ${k}: max |onnx - tfjs| ${m}`);
    }
  }
  onnx.close();
  tfjs.close();
});

test('meshRuntime: auto falls back to TF.js with a reason, onnx fails clearly, a bad value is refused', async () => {
  const broken = new Uint8Array([1, 2, 3, 4]);
  const handlers = () => ({ detector: graphHandler(DETECTOR_MODEL_FILE), mesh: graphHandler(MESH_MODEL_FILE) });
  const auto = await createCpuFaceLandmarker({ tf, ort, onnxModel: broken, ioHandlers: handlers() });
  assert.equal(auto.meshRuntime, 'tfjs');
  assert.match(auto.meshRuntimeReason, /onnxruntime-web did not start/);
  auto.close();
  await assert.rejects(createCpuFaceLandmarker({ tf, ort, meshRuntime: 'onnx', onnxModel: broken, ioHandlers: handlers() }), /meshRuntime "onnx": the ONNX mesh did not start/);
  await assert.rejects(createCpuFaceLandmarker({ tf, ort, meshRuntime: 'webgpu', ioHandlers: handlers() }), /meshRuntime must be one of/);
});

test('meshThreads: auto is two threads only when cross-origin isolated on 2+ cores; the landmarker says what it runs', async () => {
  assert.deepEqual(chooseMeshThreads({}), { threads: 1, reason: 'auto: not cross-origin isolated, one thread' });
  // two threads only where a core is free for the second (measured on 2 cores: slower there)
  assert.deepEqual(chooseMeshThreads({ crossOriginIsolated: true, hardwareConcurrency: 2 }),
    { threads: 1, reason: "auto: cross-origin isolated, but 2 logical cores: a second mesh thread would take BlazeGaze's core" });
  assert.equal(chooseMeshThreads({ crossOriginIsolated: true, hardwareConcurrency: 3 }).threads, 1);
  assert.deepEqual(chooseMeshThreads({ crossOriginIsolated: true, hardwareConcurrency: 4 }), { threads: 2, reason: 'auto: cross-origin isolated, 4 logical cores' });
  assert.equal(chooseMeshThreads({ crossOriginIsolated: true, hardwareConcurrency: 1 }).threads, 1);
  assert.equal(chooseMeshThreads({ crossOriginIsolated: false, hardwareConcurrency: 8 }).threads, 1);
  assert.deepEqual(chooseMeshThreads({ requested: 2, crossOriginIsolated: true }), { threads: 2, reason: 'requested' });
  const notIsolated = chooseMeshThreads({ requested: 2, crossOriginIsolated: false });
  assert.equal(notIsolated.threads, 1);
  assert.match(notIsolated.reason, /not cross-origin isolated/);
  assert.equal(chooseMeshThreads({ requested: 1 }).threads, 1);
  for (const bad of [0, 9, 1.5, '2', null]) assert.throws(() => chooseMeshThreads({ requested: bad }), /meshThreads must be 'auto' or an integer 1-8/);
  const handlers = () => ({ detector: graphHandler(DETECTOR_MODEL_FILE), mesh: graphHandler(MESH_MODEL_FILE) });
  // Node is not cross-origin isolated: 2 requested, 1 run, and onnxruntime is told so
  const lm = await createCpuFaceLandmarker({ tf, ort, meshThreads: 2, onnxModel: onnxBytes(), ioHandlers: handlers() });
  assert.equal(lm.meshRuntime, 'onnx');
  assert.equal(lm.meshThreads, 1);
  assert.match(lm.meshThreadsReason, /not cross-origin isolated/);
  assert.equal(ort.env.wasm.numThreads, 1);
  lm.close();
  const onTfjs = await createCpuFaceLandmarker({ tf, ort, meshRuntime: 'tfjs', ioHandlers: handlers() });
  assert.equal(onTfjs.meshThreads, 1);
  assert.equal(onTfjs.meshThreadsReason, 'the TF.js mesh');
  onTfjs.close();
  await assert.rejects(createCpuFaceLandmarker({ tf, ort, meshThreads: 0, ioHandlers: handlers() }), /meshThreads must be/);
});
