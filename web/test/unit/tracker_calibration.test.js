// Calibration sample collection: only usable (eyes open) and still frames inside the window;
// clickstream points with a time-to-live and a cap.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { CalibrationCollector, binocularIris, evenlySpaced, onFixation } from '../../src/tracker/calibration.js';

const frame = (t, { usable = true, x = 0, yaw = 0 } = {}) => ({
  t, usable, faceOriginCm: [x, 0, 60], anglesDeg: [yaw, 0, 0], payload: t,
});

test('stillness: head speed and rotation speed limits', () => {
  const c = new CalibrationCollector({ maxHeadSpeedCmS: 6, maxHeadRotDegS: 25 });
  assert.equal(c.addFrame(frame(0)).still, false, 'no previous frame');
  assert.equal(c.addFrame(frame(100, { x: 0.5 })).still, true, '5 cm/s');
  assert.equal(c.addFrame(frame(200, { x: 1.2 })).still, false, '7 cm/s');
  assert.equal(c.addFrame(frame(300, { x: 1.2, yaw: 2 })).still, true, '20 deg/s');
  assert.equal(c.addFrame(frame(400, { x: 1.2, yaw: 5 })).still, false, '30 deg/s');
  assert.equal(c.addFrame(frame(500, { x: 1.2, yaw: 5, usable: false })).still, false, 'eyes closed');
});

test('window samples: usable, still, inside [from, to], at most maxSamplesPerPoint', () => {
  const c = new CalibrationCollector({ maxSamplesPerPoint: 3 });
  for (let t = 0; t <= 1000; t += 100) c.addFrame(frame(t, { usable: t !== 500 }));
  // t=0: no previous; t=500 unusable; t=600: previous unusable -> not still
  assert.deepEqual(c.samplesIn(0, 1000).length, 3);
  const c2 = new CalibrationCollector({ maxSamplesPerPoint: 100 });
  for (let t = 0; t <= 1000; t += 100) c2.addFrame(frame(t, { usable: t !== 500 }));
  assert.deepEqual(c2.samplesIn(0, 1000).map((f) => f.t), [100, 200, 300, 400, 700, 800, 900, 1000]);
  assert.deepEqual(c2.samplesIn(250, 450).map((f) => f.t), [300, 400]);
  const p = c2.addCalibrationPoint([0.1, -0.2], 250, 450);
  assert.deepEqual(p.target, [0.1, -0.2]);
  assert.equal(c2.activePoints(1000).length, 1);
  assert.equal(c2.addCalibrationPoint([0, 0], 2000, 3000).records.length, 0, 'an empty window adds no point');
  assert.equal(c2.points.length, 1);
  assert.throws(() => c2.samplesIn(5, 1), /toMs >= fromMs/);
});

test('frame buffer keeps bufferMs of history', () => {
  const c = new CalibrationCollector({ bufferMs: 300 });
  for (let t = 0; t <= 1000; t += 100) c.addFrame(frame(t));
  assert.deepEqual(c.frames.map((f) => f.t), [700, 800, 900, 1000]);
});

test('frame buffer is bounded by count too (a clock that does not advance, or a huge bufferMs)', () => {
  const c = new CalibrationCollector({ bufferMs: 1e9, maxBufferFrames: 5 });
  for (let t = 0; t <= 1000; t += 100) c.addFrame(frame(t));
  assert.deepEqual(c.frames.map((f) => f.t), [600, 700, 800, 900, 1000]);
  const d = new CalibrationCollector();
  for (let i = 0; i < 3100; i++) d.addFrame(frame(0));
  assert.equal(d.frames.length, 3000);
});

test('clickstream: time-to-live and cap', () => {
  const c = new CalibrationCollector({ clickWindowMs: 250, clickTtlMs: 1000, clickCap: 2 });
  for (let t = 0; t <= 3000; t += 100) {
    c.addFrame(frame(t));
    if (t === 1000 || t === 1500 || t === 2000) c.addClick([t / 10000, 0], t);
  }
  // click at 1000 uses frames 800..1000; the cap of 2 drops it when the third arrives
  assert.deepEqual(c.clicks.map((p) => p.t), [1500, 2000]);
  assert.deepEqual(c.clicks[0].records.map((f) => f.t), [1300, 1400, 1500]);
  assert.deepEqual(c.activePoints(2600).map((p) => p.t), [2000], 'the 1500 click expired (ttl 1000 ms)');
  assert.deepEqual(c.activePoints(3100), []);
});

test('window points are bounded: the oldest go first (the Python twin alike)', () => {
  const c = new CalibrationCollector({ maxPoints: 3 });
  for (let t = 0; t <= 1000; t += 100) c.addFrame(frame(t));
  for (let i = 0; i < 5; i++) c.addCalibrationPoint([i / 10, 0], 0, 1000);
  assert.deepEqual(c.points.map((p) => p.target[0]), [0.2, 0.3, 0.4]);
  assert.equal(new CalibrationCollector().options.maxPoints, 64);
});

test('evenly spaced selection', () => {
  assert.deepEqual(evenlySpaced([1, 2, 3, 4, 5, 6], 3), [2, 4, 6], "indices floor((i + 0.5) * 6 / 3) = 1, 3, 5");
  assert.deepEqual(evenlySpaced([1, 2], 3), [1, 2]);
});

test('window samples keep only the fixation: frames before the eyes landed are dropped', () => {
  const c = new CalibrationCollector({ maxSamplesPerPoint: 100 });
  // eyes still on the previous dot until t=300 (iris x 0.10), then on this one (iris x -0.02 +- noise)
  for (let t = 0; t <= 1000; t += 100) {
    c.addFrame({ ...frame(t), iris: t <= 300 ? [0.1, 0.0] : [-0.02 + (t % 200 ? 0.01 : -0.01), 0.005] });
  }
  assert.deepEqual(c.samplesIn(100, 1000).map((f) => f.t), [400, 500, 600, 700, 800, 900, 1000]);
  assert.deepEqual(onFixation([{ t: 0, iris: [0, 0] }, { t: 1, iris: [1, 1] }], 0.06).length, 2, 'fewer than 3: all kept');
  assert.deepEqual(binocularIris(Float64Array.from([0.1, 0.2, 0.3, 0.0, 0.3, 0.3])), [0.2, 0.1]);
  assert.equal(binocularIris(null), null);
});
