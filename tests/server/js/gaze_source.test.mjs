// node --test tests/server/js/ : the study page's gaze-source helpers (web/public/study/gaze_source.js).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { SAMPLE_STATES, collectValidation, sampleState } from '../../../web/public/study/gaze_source.js';

test('one state vocabulary: the tracker states pass, anything else is noFace, ok needs a point', () => {
  assert.deepEqual(SAMPLE_STATES, ['ok', 'blink', 'noFace', 'uncalibrated']);
  assert.equal(sampleState({ state: 'ok', x: 0.1, y: 0 }), 'ok');
  assert.equal(sampleState({ state: 'ok', x: null, y: 0 }), 'noFace');
  assert.equal(sampleState({ x: 0, y: 0 }), 'ok');
  for (const s of ['blink', 'noFace', 'uncalibrated']) assert.equal(sampleState({ state: s, x: null, y: null }), s);
  assert.equal(sampleState({ state: 'lost' }), 'noFace');
});

test('validation keeps every sample with its state and distance (not-ok ones count as data loss)', async () => {
  let listener = null;
  const source = { onGaze: (cb) => { listener = cb; return () => { listener = null; }; } };
  const ui = { pointMs: 1, show: async () => {}, hide: () => {} };
  const feed = [{ t_ms: 5, x: 0.1, y: 0, state: 'ok', distance_cm: 55 }, { t_ms: 6, x: null, y: null, state: 'blink' },
    { t_ms: 7, x: 0.2, y: 0, state: 'uncalibrated' }];
  const sleep = async () => { if (listener) feed.forEach((s) => listener(s)); };
  const r = await collectValidation(source, [{ x: 0, y: 0 }], ui, { settleMs: 0, sleep });
  assert.deepEqual(r.points[0].samples, [
    { t_ms: 5, x: 0.1, y: 0, state: 'ok', distance_cm: 55 },
    { t_ms: 6, x: null, y: null, state: 'blink' },
    { t_ms: 7, x: null, y: null, state: 'uncalibrated' },
  ]);
});
