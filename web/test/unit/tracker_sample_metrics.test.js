// GazeSample construction and validation metrics, against hand-computed values.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { makeGazeSample, gazeConfidence, headPoseFrom } from '../../src/tracker/sample.js';
import { validationMetrics, targetGrid } from '../../src/tracker/metrics.js';
import { GazePipeline } from '../../src/tracker/pipeline.js';
import { Screen } from '../../src/geometry/screen.js';

const close = (a, b, tol = 1e-6) => assert.ok(Math.abs(a - b) <= tol, `${a} != ${b}`);
const screen = new Screen({ widthCm: 34, heightCm: 19, widthPx: 1920, heightPx: 1080 });
const I = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];

test('GazeSample: pixels from normalised, coordinates only when ok', () => {
  const s = makeGazeSample({ t: 5, state: 'ok', x: 0.25, y: -0.5, screen, fixationId: 3, confidence: 2 });
  assert.equal(s.xPx, 1440);
  assert.equal(s.yPx, 0);
  assert.equal(s.fixationId, 3);
  assert.equal(s.confidence, 1, 'confidence is clamped to [0, 1]');
  for (const state of ['blink', 'noFace', 'uncalibrated']) {
    const b = makeGazeSample({ t: 5, state, x: 0.25, y: 0.1, screen, fixationId: 3, confidence: 0.9 });
    assert.deepEqual([b.x, b.y, b.xPx, b.yPx, b.fixationId, b.confidence], [null, null, null, null, null, 0]);
  }
  assert.throws(() => makeGazeSample({ t: 0, state: 'ok', x: NaN, y: 0, screen }), /finite/);
  assert.throws(() => makeGazeSample({ t: 0, state: 'gazing', screen }), /unknown gaze state/);
});

test('confidence: eye openness times frontality', () => {
  const pose = headPoseFrom(I, [0, 0, 60]);
  close(gazeConfidence([0.3, 0.35], 0.2, pose), 0.5);
  close(gazeConfidence([0.5, 0.5], 0.2, pose), 1);
  assert.equal(gazeConfidence([0.1, 0.5], 0.2, pose), 0);
  assert.equal(gazeConfidence(null, 0.2, pose), 0);
});

test('validation metrics: accuracy, precision, data loss in cm, px and degrees', () => {
  const ok = (x, y) => ({ state: 'ok', x, y, faceDistanceCm: 60 });
  const r = validationMetrics([
    { target: [0, 0], samples: [ok(0.1, 0), ok(0.1, 0), { state: 'blink', x: null, y: null }] },
    { target: [0, 0], samples: [ok(0, 0), ok(0.1, 0), ok(0, 0)] },
  ], screen);
  const [a, b] = r.points;
  close(a.dataLossPct, 100 / 3);
  close(a.accuracy.cm, 3.4);
  close(a.accuracy.px, 192);
  close(a.accuracy.deg, (Math.atan2(3.4, 60) * 180) / Math.PI);
  close(a.accuracy.deg, 3.24329, 1e-5);
  close(a.precision.cm, 0);
  close(b.accuracy.cm, 3.4 / 3);
  close(b.precision.cm, 3.4, 1e-9);
  close(b.precision.px, 192, 1e-9);
  close(r.overall.accuracy.cm, (3.4 + 3.4 / 3) / 2);
  close(r.overall.precision.cm, 1.7);
  close(r.overall.dataLossPct, 100 / 6);
  assert.equal(r.overall.valid, 5);
  // vertical offsets use the screen height: 0.1 * 19 cm
  const v = validationMetrics([{ target: [0, 0.1], samples: [ok(0, 0)] }], screen);
  close(v.points[0].accuracy.cm, 1.9);
  assert.equal(v.points[0].precision.cm, null);
  const none = validationMetrics([{ target: [0, 0], samples: [] }], screen);
  assert.equal(none.overall.dataLossPct, 100);
  assert.equal(none.overall.accuracy.cm, null);
});

test('target grids', () => {
  assert.deepEqual(targetGrid(9)[0], [-0.4, -0.4]);
  assert.deepEqual(targetGrid(9)[4], [0, 0]);
  assert.equal(targetGrid(5).length, 5);
  assert.throws(() => targetGrid(7), /5 or 9/);
});

test('pipeline: states, smoothing of ok samples only, fixation ids', () => {
  const p = new GazePipeline(screen, { smoothing: { minCutoffHz: 1, beta: 0 } });
  const face = { status: 'ok', eyeState: 'open', ear: [0.3, 0.3], R: I, faceOriginCm: [0, 0, 60] };
  assert.equal(p.step(0, { status: 'no_face', eyeState: null, ear: null, R: null, faceOriginCm: null }, [0, 0]).sample.state, 'noFace');
  assert.equal(p.step(10, { ...face, status: 'too_small', R: null, faceOriginCm: null }, [0, 0]).sample.state, 'noFace');
  assert.equal(p.step(20, { ...face, eyeState: 'closed' }, [0, 0]).sample.state, 'blink');
  const u = p.step(30, face, null).sample;
  assert.equal(u.state, 'uncalibrated');
  assert.equal(u.x, null);
  assert.equal(u.faceDistanceCm, 60);
  assert.equal(u.headPose.yawDeg, 0);
  const a = p.step(100, face, [0, 0]).sample;
  assert.equal(a.x, 0, 'first ok sample passes through');
  const b = p.step(200, face, [1, 0]).sample;
  close(b.x, 0.3858695);
  close(b.confidence, 0.5);
});
