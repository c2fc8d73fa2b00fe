// The one tracker result ({sample, events, features, timings}): its fields are those of
// tests/tracker/vectors/result_fields.json (Python's TrackerResult is checked against the same file),
// its features are the Python golden values on the astronaut, and its buffers can be transferred
// without breaking the Tracker that made them.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { gunzipSync } from 'node:zlib';
import { Screen } from '../../src/geometry/screen.js';
import { landmarkBox, meanLuma } from '../../src/image_stats.js';
import { resultTransfer } from '../../src/tracker/result.js';
import { Tracker } from '../../src/tracker/tracker.js';
import { GOLDEN_DIR, REPO_ROOT, loadFaceModel, loadGolden, readRGB } from './golden.js';

const fields = JSON.parse(readFileSync(path.join(REPO_ROOT, 'tests', 'tracker', 'vectors', 'result_fields.json'), 'utf8'));
const golden = loadGolden();
const c = golden.cases.find((x) => x.name === 'astronaut');
const lm = Float64Array.from(c.landmarks_px.flat());
const image = readRGB(c.image.file, c.image.width, c.image.height);

function tracker() {
  const t = new Tracker(loadFaceModel(), new Screen(), null);
  t.configure(c.intrinsics);
  return t;
}

test('a result has exactly the shared fields; features only on request', () => {
  const t = tracker();
  const plain = t.process(0, lm, image, 1);
  assert.deepEqual(Object.keys(plain).sort(), [...fields.TrackerResult].sort());
  assert.deepEqual(Object.keys(plain.timings).sort(), [...fields.FrameTimings].sort());
  assert.equal(plain.features, null);
  const r = t.process(33, lm, image, 1, { features: true });
  assert.deepEqual(Object.keys(r.features).sort(), [...fields.ResultFeatures].sort());
  assert.equal(r.sample.state, 'uncalibrated');
});

test('features are the Python golden values on the astronaut (pose, eye state, eye patch bit for bit)', () => {
  const e = c.expected;
  const f = tracker().process(0, lm, image, c.num_faces, { features: true }).features;
  assert.equal(f.status, 'ok');
  assert.equal(f.eyeState, e.eye_state);
  assert.equal(f.numFaces, c.num_faces);
  assert.deepEqual(Array.from(f.landmarksPx), Array.from(lm));
  for (let i = 0; i < 9; i++) assert.ok(Math.abs(f.R[i] - e.R[Math.floor(i / 3)][i % 3]) < 1e-6, `R[${i}]`);
  for (let k = 0; k < 3; k++) assert.ok(Math.abs(f.faceOriginCm[k] - e.face_origin_cm[k]) < 1e-4, `origin[${k}]`);
  assert.ok(Math.abs(f.faceWidthCm - e.face_width_cm) < 1e-6);
  assert.ok(Math.abs(f.distanceCm - Math.hypot(...e.face_origin_cm)) < 1e-3);
  for (let k = 0; k < 6; k++) assert.ok(Math.abs(f.eyeFeatures[k] - e.eye_features[k]) < 1e-6);
  const patch = new Uint8Array(gunzipSync(readFileSync(path.join(GOLDEN_DIR, e.patch_file))));
  assert.equal(f.eyePatch.length, 128 * 512 * 3);
  assert.deepEqual(Buffer.from(f.eyePatch), Buffer.from(patch), 'the eye patch is Python\'s, without a model too');
  assert.equal(f.faceLuma, meanLuma(image, landmarkBox(lm)));
  assert.ok(f.faceLuma > 20 && f.faceLuma < 235);
  // the patch's corners, mapped by the patch homography, land on the patch's corners
  const H = e.patch_homography;
  const toPatch = (u, v) => {
    const w = H[2][0] * u + H[2][1] * v + H[2][2];
    return [(H[0][0] * u + H[0][1] * v + H[0][2]) / w, (H[1][0] * u + H[1][1] * v + H[1][2]) / w];
  };
  const want = [[-0.5, -0.5], [511.5, -0.5], [511.5, 127.5], [-0.5, 127.5]];
  for (let k = 0; k < 4; k++) {
    const [x, y] = toPatch(f.eyePatchCornersPx[2 * k], f.eyePatchCornersPx[2 * k + 1]);
    assert.ok(Math.hypot(x - want[k][0], y - want[k][1]) < 1e-3, `corner ${k}: ${x}, ${y}`);
  }
});

test('without a face: status no_face and no measurements', () => {
  const f = tracker().process(0, null, image, 0, { features: true }).features;
  assert.equal(f.status, 'no_face');
  for (const k of ['landmarksPx', 'R', 'faceOriginCm', 'distanceCm', 'eyePatch', 'eyePatchCornersPx', 'eyeFeatures', 'faceLuma', 'ear']) assert.equal(f[k], null, k);
});

test('transferring a result\'s buffers leaves the Tracker working', () => {
  const t = tracker();
  const r = t.process(0, lm, image, 1, { features: true });
  const buffers = resultTransfer(r);
  assert.equal(buffers.length, 3);
  const moved = structuredClone(r, { transfer: buffers });
  assert.equal(r.features.eyePatch.byteLength, 0, 'transferred, not copied');
  assert.equal(moved.features.eyePatch.length, 128 * 512 * 3);
  const again = t.process(33, lm, image, 1, { features: true });
  assert.deepEqual(Buffer.from(again.features.eyePatch), Buffer.from(moved.features.eyePatch));
  assert.deepEqual(resultTransfer(t.process(66, lm, image, 1)), []);
});
