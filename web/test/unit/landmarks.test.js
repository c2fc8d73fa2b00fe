// The landmark interface's pure parts: largest face wins, pixels, counts; camera error messages.

import assert from 'node:assert/strict';
import { test } from 'node:test';

import { largestFaceToPixels } from '../../src/landmark_result.js';
import * as ids from '../../src/landmark_ids.js';
import { cameraErrorMessage } from '../../src/demo/camera.js';

function face(cx, cy, size, n = 478) {
  return Array.from({ length: n }, (_, i) => ({
    x: cx + size * Math.cos(i),
    y: cy + size * Math.sin(i),
    z: 0.01 * (i % 7),
  }));
}

test('largest face wins, landmarks in pixels (u, v, z * width), all faces counted', () => {
  const r = largestFaceToPixels([face(0.2, 0.3, 0.05), face(0.6, 0.5, 0.2), face(0.8, 0.8, 0.01)], 640, 480);
  assert.equal(r.facePresent, true);
  assert.equal(r.numFaces, 3);
  assert.equal(r.landmarksPx.length, 478 * 3);
  const big = face(0.6, 0.5, 0.2);
  assert.equal(r.landmarksPx[3 * 10], big[10].x * 640);
  assert.equal(r.landmarksPx[3 * 10 + 1], big[10].y * 480);
  assert.equal(r.landmarksPx[3 * 10 + 2], big[10].z * 640);
  assert.equal(r.width, 640);
  assert.equal(r.height, 480);
});

test('no face and wrong landmark counts', () => {
  assert.deepEqual(largestFaceToPixels([], 640, 480), { facePresent: false, landmarksPx: null, numFaces: 0, width: 640, height: 480 });
  assert.throws(() => largestFaceToPixels([face(0.5, 0.5, 0.1, 468)], 640, 480), /468 landmarks, expected 478/);
});

test('landmark ids mirror webeyetrack/geometry/landmark_ids.py', async () => {
  const { readFileSync } = await import('node:fs');
  const { REPO_ROOT } = await import('./golden.js');
  const py = readFileSync(`${REPO_ROOT}/webeyetrack/geometry/landmark_ids.py`, 'utf8');
  const defs = [...py.matchAll(/^([A-Z][A-Z0-9_]+)\s*=\s*(.+)$/gm)];
  assert.ok(defs.length >= 10);
  for (const [, name, value] of defs) {
    assert.ok(name in ids, `landmark_ids.js lacks ${name}`);
    const expected = JSON.parse(value.trim().replace(/^\((.*)\)$/, '[$1]'));
    assert.deepEqual(Array.isArray(expected) ? [...ids[name]] : ids[name], expected, name);
  }
});

test('camera errors become messages a participant can act on', () => {
  assert.equal(cameraErrorMessage({ name: 'NotAllowedError' }).code, 'denied');
  assert.match(cameraErrorMessage({ name: 'NotAllowedError' }).message, /permission/i);
  assert.equal(cameraErrorMessage({ name: 'NotFoundError' }).code, 'no-camera');
  assert.equal(cameraErrorMessage({ name: 'NotReadableError' }).code, 'busy');
  assert.equal(cameraErrorMessage({ name: 'SecurityError' }).code, 'insecure');
  assert.equal(cameraErrorMessage(new TypeError('x')).code, 'unsupported');
  assert.match(cameraErrorMessage(new Error('odd')).message, /odd/);
});
