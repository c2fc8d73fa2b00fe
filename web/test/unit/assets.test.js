// Asset location (web/src/assets.js): one assetBase gives every asset URL; explicit options win;
// the package's prebuilt canonical face (web/assets/face_geometry.json) is what Python extracts.

import assert from 'node:assert/strict';
import { existsSync, readFileSync } from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';

import { ASSET_LAYOUT, assetUrls } from '../../src/assets.js';
import { FaceModel } from '../../src/geometry/face_model.js';

// options.js loads @mediapipe/face_mesh (through the landmark backends), which reads `navigator`
globalThis.navigator ??= /** @type {any} */ ({ userAgent: 'node' });
const { TRACKER_DEFAULTS, resolveOptions } = await import('../../src/tracker/options.js');

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
const DISPLAY = { width: 1280, height: 800 };

test('assetUrls: every asset under one base, relative bases against the page, a trailing slash added', () => {
  const u = assetUrls('https://cdn.example.org/wet/0.1.0', 'https://lab.example.org/exp/index.html');
  assert.deepEqual(Object.keys(u).sort(), Object.keys(ASSET_LAYOUT).sort());
  assert.equal(u.workerUrl, 'https://cdn.example.org/wet/0.1.0/tracker_worker.js');
  assert.equal(u.landmarkModelBase, 'https://cdn.example.org/wet/0.1.0/landmarks/');
  assert.equal(u.modelUrl, 'https://cdn.example.org/wet/0.1.0/models/blazegaze/');
  assert.equal(u.tfjsWasmBase, 'https://cdn.example.org/wet/0.1.0/tfjs-backend-wasm/');
  const rel = assetUrls('vendor/wet/', 'https://lab.example.org/exp/index.html');
  assert.equal(rel.faceGeometryUrl, 'https://lab.example.org/exp/vendor/wet/face_geometry.json');
  assert.throws(() => assetUrls('relative/', undefined), RangeError);
});

test('resolveOptions: assetBase fills the asset options not given; without it the server routes stay', () => {
  const o = resolveOptions({ assetBase: 'https://cdn.example.org/wet/', modelUrl: null, tfjsWasmBase: '/wasm/' }, DISPLAY);
  assert.equal(o.assetBase, 'https://cdn.example.org/wet/');
  assert.equal(o.workerUrl, 'https://cdn.example.org/wet/tracker_worker.js');
  assert.equal(o.landmarkWorkerUrl, 'https://cdn.example.org/wet/landmark_worker.js');
  assert.equal(o.faceMeshBase, 'https://cdn.example.org/wet/face_mesh/');
  assert.equal(o.modelUrl, null, 'an explicit null (no model) wins');
  assert.equal(o.tfjsWasmBase, '/wasm/', 'an explicit option wins');
  const d = resolveOptions({}, DISPLAY);
  for (const k of Object.keys(ASSET_LAYOUT)) assert.equal(d[k], TRACKER_DEFAULTS[k], k);
  assert.equal(d.assetBase, null);
});

test('resolveOptions: holdInput is null (the loop chooses), true, false or adaptive', () => {
  assert.equal(resolveOptions({}, DISPLAY).holdInput, null);
  for (const v of [true, false, 'adaptive']) assert.equal(resolveOptions({ holdInput: v }, DISPLAY).holdInput, v);
  for (const v of ['yes', 1, 0]) assert.throws(() => resolveOptions({ holdInput: v }, DISPLAY), /holdInput/);
});

test('the packaged face_geometry.json loads and equals the one `webeyetrack build-assets` writes', { skip: !existsSync(path.join(ROOT, 'webeyetrack', 'assets', 'face_geometry.json')) && 'webeyetrack build-assets not run' }, () => {
  const packaged = JSON.parse(readFileSync(path.join(ROOT, 'web', 'assets', 'face_geometry.json'), 'utf8'));
  const built = JSON.parse(readFileSync(path.join(ROOT, 'webeyetrack', 'assets', 'face_geometry.json'), 'utf8'));
  assert.deepEqual(packaged, built);
  const m = FaceModel.fromJSON(packaged);
  assert.equal(m.vertices.length, 468 * 3);
  assert.ok(m.procrustesIds.length > 0);
});
