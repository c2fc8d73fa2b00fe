// The demo's face-positioning guide (web/src/demo/guide.js): thresholds, order of the advice,
// face box and luminance, on hand-made inputs.

import assert from 'node:assert/strict';
import { test } from 'node:test';

import { adviseFacePosition, GUIDE_DEFAULTS, landmarkBox, meanLuma } from '../../src/demo/guide.js';

const good = { facePresent: true, measured: true, distanceCm: 60, luma: 120, centre: [0.5, 0.5] };

test('advice: no face, too small, light, distance, centring, good', () => {
  assert.equal(adviseFacePosition({ ...good, facePresent: false }).code, 'no-face');
  assert.equal(adviseFacePosition({ ...good, measured: false }).code, 'too-small');
  assert.equal(adviseFacePosition({ ...good, distanceCm: 34.9 }).code, 'too-near');
  assert.equal(adviseFacePosition({ ...good, distanceCm: 35 }).code, 'good');
  assert.equal(adviseFacePosition({ ...good, distanceCm: 90.1 }).code, 'too-far');
  assert.equal(adviseFacePosition({ ...good, luma: 49 }).code, 'too-dark');
  assert.equal(adviseFacePosition({ ...good, luma: 216 }).code, 'too-bright');
  // Lighting comes before distance (a dark face's distance is unreliable).
  assert.equal(adviseFacePosition({ ...good, luma: 20, distanceCm: 120 }).code, 'too-dark');
  assert.match(adviseFacePosition({ ...good, distanceCm: 30 }).message, /too near \(30 cm\)/);
  assert.equal(adviseFacePosition(good).code, 'good');
  assert.equal(adviseFacePosition({ ...good, luma: null }).code, 'good');
  assert.equal(adviseFacePosition({ ...good, distanceCm: 100 }, { maxDistanceCm: 120 }).code, 'good');
  assert.deepEqual(GUIDE_DEFAULTS, { minDistanceCm: 35, maxDistanceCm: 90, maxOffCentre: 0.2, minLuma: 50, maxLuma: 215 });
});

test('centring hints are in the participant\'s own directions', () => {
  // Face on the camera image's left = on the participant's right: they should move to their left.
  assert.match(adviseFacePosition({ ...good, centre: [0.2, 0.5] }).message, /move to your left a little/);
  assert.match(adviseFacePosition({ ...good, centre: [0.8, 0.5] }).message, /move to your right a little/);
  assert.match(adviseFacePosition({ ...good, centre: [0.5, 0.2] }).message, /move down a little/);
  assert.match(adviseFacePosition({ ...good, centre: [0.85, 0.8] }).message, /move to your right and up a little/);
  assert.equal(adviseFacePosition({ ...good, centre: [0.69, 0.31] }).code, 'good');
});

test('landmark box and mean luminance', () => {
  const lm = [10, 20, 0, 30, 5, 1, 20, 40, -1];
  assert.deepEqual(landmarkBox(lm), { u0: 10, v0: 5, u1: 30, v1: 40 });
  // 4 x 2 RGBA image: left half black, right half white.
  const w = 4, h = 2;
  const data = new Uint8ClampedArray(w * h * 4);
  for (let y = 0; y < h; y++) for (let x = 2; x < w; x++) data.fill(255, 4 * (y * w + x), 4 * (y * w + x) + 4);
  const image = { data, width: w, height: h };
  assert.ok(Math.abs(meanLuma(image, { u0: 0, v0: 0, u1: 3, v1: 1 }, 1) - 127.5) < 1e-9);
  assert.equal(meanLuma(image, { u0: 0, v0: 0, u1: 1, v1: 1 }, 1), 0);
  assert.ok(Math.abs(meanLuma(image, { u0: 2, v0: 0, u1: 9, v1: 9 }, 1) - 255) < 1e-9);
  assert.equal(meanLuma(image, { u0: 10, v0: 10, u1: 12, v1: 12 }, 1), null);
});
