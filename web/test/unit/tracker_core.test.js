// Tracker end to end in Node on a real face (golden astronaut landmarks + image) with the test
// fixture model (tests/tracker/fixtures/test_model: random weights, NOT a gaze model): states go
// uncalibrated -> ok after calibration points, noFace without landmarks, no gaze without a model,
// and the tensor count is stable over many frames and re-calibrations.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import * as tf from '@tensorflow/tfjs';
import { setWasmPaths } from '@tensorflow/tfjs-backend-wasm';
import { Tracker } from '../../src/tracker/tracker.js';
import { GazeModel } from '../../src/tracker/gaze_model.js';
import { Screen, screenTransform } from '../../src/geometry/screen.js';
import { REPO_ROOT, diskModelHandler, loadFaceModel, loadGolden, readRGB } from './golden.js';

const modelDir = path.join(REPO_ROOT, 'tests', 'tracker', 'fixtures', 'test_model');

const diskHandler = (dir) => diskModelHandler(tf, dir);

const wasmDir = path.dirname(createRequire(import.meta.url).resolve('@tensorflow/tfjs-backend-wasm/dist/tfjs-backend-wasm.wasm'));

async function loadTestModel() {
  setWasmPaths(wasmDir + path.sep);
  assert.ok(await tf.setBackend('wasm'));
  const card = JSON.parse(fs.readFileSync(path.join(modelDir, 'model_card.json'), 'utf8'));
  assert.equal(card.test_fixture, true);
  return GazeModel.load(tf, { card, encoder: diskHandler(path.join(modelDir, 'encoder')), head: diskHandler(path.join(modelDir, 'head')) });
}

const golden = loadGolden();
const c = golden.cases.find((x) => x.name === 'astronaut');
const lm = Float64Array.from(c.landmarks_px.flat());
const image = readRGB(c.image.file, c.image.width, c.image.height);

test('states and calibration through Tracker; tensors stable', async (t) => {
  const model = await loadTestModel();
  const core = new Tracker(loadFaceModel(), new Screen(), model, { calibration: { maxSamplesPerPoint: 3 } });
  assert.throws(() => core.process(0, lm, image), /configure/);
  core.configure(c.intrinsics);
  let tMs = 0;
  const frame = (landmarks = lm) => core.process((tMs += 33), landmarks, image, 1);
  const first = frame();
  assert.equal(first.sample.state, 'uncalibrated');
  assert.equal(first.sample.x, null);
  assert.ok(first.sample.faceDistanceCm > 20 && first.sample.faceDistanceCm < 200, `distance ${first.sample.faceDistanceCm}`);
  assert.ok(first.timings.model > 0 && first.timings.eyePatch > 0);
  assert.equal(frame(null).sample.state, 'noFace');
  for (let i = 0; i < 10; i++) frame();
  const targets = [[-0.4, -0.4], [0.4, -0.4], [0, 0], [-0.4, 0.4], [0.4, 0.4]];
  let res;
  for (const target of targets) {
    const from = tMs;
    for (let i = 0; i < 6; i++) frame();
    res = core.addCalibrationPoint(target, from + 1, tMs);
    assert.equal(res.samples, 3, 'a still face with open eyes: every frame usable, capped at 3');
  }
  t.diagnostic(`adaptation on ${res.adapt.samples} samples: loss ${res.adapt.startLoss.toFixed(4)} -> ${res.adapt.finalLoss.toFixed(4)}`);
  assert.equal(res.adapt.samples, 15);
  assert.ok(res.adapt.finalLoss < res.adapt.startLoss);
  const s = frame().sample;
  assert.equal(s.state, 'ok');
  assert.ok(Number.isFinite(s.x) && Number.isFinite(s.xPx));
  const before = tf.memory().numTensors;
  for (let i = 0; i < 30; i++) frame(i % 7 === 0 ? null : lm);
  core.addCalibrationPoint([0, 0], tMs - 200, tMs);
  for (let i = 0; i < 30; i++) frame();
  assert.equal(tf.memory().numTensors, before, 'no tensor leaks over frames and re-calibration');
  core.resetCalibration();
  assert.equal(frame().sample.state, 'uncalibrated');
  core.dispose();
});

test('answers on the participant\'s screen: the card\'s output_screen is re-expressed exactly', async () => {
  const model = await loadTestModel();
  const user = new Screen({ widthCm: 52.7, heightCm: 29.6, widthPx: 2560, heightPx: 1440, cameraOffsetCm: 2.5 });
  const tr = screenTransform(model.screen, user);
  assert.notDeepEqual(tr.scale, [1, 1]);
  const out = [];
  for (const [screen, target] of [[new Screen(), [0.3, -0.2]], [user, tr.apply([0.3, -0.2])]]) {
    const core = new Tracker(loadFaceModel(), screen, model, { calibration: { maxSamplesPerPoint: 3 } });
    core.configure(c.intrinsics);
    for (let i = 0; i < 6; i++) core.process(i * 33, lm, image, 1);
    core.addCalibrationPoint(/** @type {[number, number]} */ (target), 1, 5 * 33);
    const s = core.process(6 * 33, lm, image, 1).sample;
    out.push([s.x, s.y]);
    core.resetCalibration();
  }
  const want = tr.apply(/** @type {[number, number]} */ (out[0]));
  assert.ok(Math.abs(want[0] - out[1][0]) < 1e-5 && Math.abs(want[1] - out[1][1]) < 1e-5, `${want} vs ${out[1]}`);
  model.dispose?.();
});

test('without a model: faces tracked, gaze uncalibrated, calibration refused', () => {
  const core = new Tracker(loadFaceModel(), new Screen(), null);
  core.configure(c.intrinsics);
  const r = core.process(0, lm, image);
  assert.equal(r.sample.state, 'uncalibrated');
  assert.ok(r.sample.headPose);
  assert.throws(() => core.addCalibrationPoint([0, 0], 0, 10), /no gaze model/);
});
