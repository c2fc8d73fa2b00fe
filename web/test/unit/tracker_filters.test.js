// One Euro smoothing and online I-VT fixation detection, against hand-computed values.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { OneEuroFilter, smoothingAlpha } from '../../src/tracker/one_euro.js';
import { FixationDetector, angularVelocityDegS } from '../../src/tracker/fixation.js';
import { Screen } from '../../src/geometry/screen.js';

const close = (a, b, tol = 1e-6) => assert.ok(Math.abs(a - b) <= tol, `${a} != ${b}`);

test('smoothing alpha: fc = 1 Hz, dt = 0.1 s -> 1 / (1 + 1/(0.2 pi)) = 0.385869', () => {
  close(smoothingAlpha(1, 0.1), 0.3858695, 1e-6);
});

test('One Euro with beta = 0 is a fixed low-pass; the first sample passes through', () => {
  const f = new OneEuroFilter({ minCutoffHz: 1, beta: 0 });
  assert.deepEqual(f.filter(0, [0, 2]), [0, 2]);
  const [x, y] = f.filter(100, [1, 2]);
  close(x, 0.3858695);
  close(y, 2);
  // next step: 0.3858695 + alpha * (1 - 0.3858695)
  close(f.filter(200, [1, 2])[0], 0.3858695 + 0.3858695 * (1 - 0.3858695));
});

test('One Euro raises the cutoff with speed (beta)', () => {
  const f = new OneEuroFilter({ minCutoffHz: 1, beta: 1, dCutoffHz: 1 });
  f.filter(0, [0]);
  // dx = 10/s, dx_hat = 0.385869 * 10 = 3.85869, fc = 4.85869 Hz, alpha = 1/(1 + 1/(2 pi 4.85869 0.1)) = 0.753257
  close(f.filter(100, [1])[0], 0.753257, 1e-5);
});

test('One Euro restarts after a gap and on non-increasing time', () => {
  const f = new OneEuroFilter({ minCutoffHz: 1, beta: 0, resetAfterMs: 250 });
  f.filter(0, [0]);
  f.filter(100, [1]);
  assert.deepEqual(f.filter(400, [5]), [5], 'gap of 300 ms > 250 ms');
  close(f.filter(500, [6])[0], 5 + 0.3858695);
  assert.deepEqual(f.filter(500, [9]), [9], 'same time restarts');
  assert.throws(() => new OneEuroFilter({ minCutoffHz: 0 }), /minCutoffHz/);
});

test('angular velocity: 0.6 deg in 20 ms at 60 cm is 30 deg/s', () => {
  const s = new Screen({ widthCm: 34, heightCm: 19 });
  const dxNorm = (Math.tan((0.6 * Math.PI) / 180) * 60) / 34;
  close(angularVelocityDegS([0, 0], [dxNorm, 0], 20, 60, s), 30, 1e-9);
});

test('I-VT: start after minDuration, end at a saccade and after a gap, ids count up', () => {
  const s = new Screen({ widthCm: 34, heightCm: 19 });
  const d = new FixationDetector({ velocityThresholdDegS: 30, minDurationMs: 60, maxGapMs: 75 }, s);
  const events = [];
  const push = (t, x, y) => {
    const r = d.push(t, x, y, 60);
    events.push(...r.events);
    return r.fixationId;
  };
  assert.equal(push(0, 0, 0), null);
  assert.equal(push(20, 0.018, 0), null, '0.018 norm = 0.585 deg in 20 ms = 29.2 deg/s: still a fixation');
  assert.equal(push(40, 0.018, 0), null);
  assert.equal(push(60, 0.018, 0), 1, 'run of 60 ms: fixation 1 starts');
  assert.equal(events.length, 1);
  assert.deepEqual({ ...events[0], x: +events[0].x.toFixed(4) }, {
    type: 'start', id: 1, t: 0, startMs: 0, durationMs: 60, x: 0.0135, y: 0, samples: 4,
  });
  assert.equal(push(80, 0.037, 0), null, '0.019 norm in 20 ms = 30.9 deg/s: a saccade');
  assert.equal(events[1].type, 'end');
  assert.equal(events[1].id, 1);
  assert.equal(events[1].t, 60);
  assert.equal(events[1].durationMs, 60);
  push(100, 0.037, 0);
  push(120, 0.037, 0);
  assert.equal(push(140, 0.037, 0), 2);
  assert.equal(push(160, null, null), 2, 'a short invalid run is bridged');
  assert.equal(push(300, 0.037, 0), null, '160 ms without a valid sample > 75 ms: fixation 2 ended');
  assert.deepEqual(events.slice(2).map((e) => [e.type, e.id, e.t]), [['start', 2, 80], ['end', 2, 140]]);
  assert.deepEqual(d.flush(), []);
});
