// WebEyeTrack's options: one table of defaults, unknown names and bad values refused.
import { test } from 'node:test';
import assert from 'node:assert/strict';

// options.js names the landmark backends, whose module loads @mediapipe/face_mesh, a browser
// script that reads `navigator` when it loads (Node 20 has none)
globalThis.navigator ??= /** @type {any} */ ({ userAgent: 'node' });
const { TRACKER_DEFAULTS, resolveOptions } = await import('../../src/tracker/options.js');

const display = { width: 1280, height: 800 };

test('defaults are filled in, the screen from the display, undefined means default', () => {
  const o = resolveOptions({ modelUrl: undefined, screen: { widthCm: 30 } }, display);
  for (const [k, v] of Object.entries(TRACKER_DEFAULTS)) if (k !== 'screen') assert.deepEqual(o[k], v, k);
  assert.deepEqual(o.screen, { widthCm: 30, heightCm: 19, cameraOffsetCm: 1, widthPx: 1280, heightPx: 800 });
  assert.equal(o.landmarks, 'auto');
  assert.equal(o.historyMax, 10000);
  assert.equal(o.statsWindow, 120);
  assert.equal(o.features, false);
});

test('unknown names and bad values are refused with the reason', () => {
  assert.throws(() => resolveOptions({ histroyMs: 5 }, display), /unknown option histroyMs/);
  assert.throws(() => resolveOptions({ backend: 'gpu' }, display), /backend must be wasm, webgl or cpu/);
  assert.throws(() => resolveOptions({ landmarks: 'tasks' }, display), /landmarks must be one of auto, face_mesh, cpu/);
  assert.throws(() => resolveOptions({ historyMax: 0 }, display), /historyMax must be an integer >= 1/);
  assert.throws(() => resolveOptions({ statsWindow: 2.5 }, display), /statsWindow must be an integer >= 1/);
  assert.throws(() => resolveOptions({ meshThreads: 0 }, display), /meshThreads must be 'auto' or an integer 1-8/);
  assert.throws(() => resolveOptions({ meshThreads: '2' }, display), /meshThreads must be 'auto' or an integer 1-8/);
  assert.equal(resolveOptions({ meshThreads: 2 }, display).meshThreads, 2);
  assert.throws(() => resolveOptions({ screen: { widthCm: -1 } }, display));
});
