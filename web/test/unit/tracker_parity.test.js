// Python <-> JS parity of the tracker pipeline on shared vectors (tests/tracker/vectors/pipeline.json,
// written by tests/tracker/make_pipeline_vectors.py from webeyetrack.tracker): the same samples
// (state, smoothed point, pixels, fixation id, confidence, distance, pose), the same fixation
// events, the same calibration stillness and window picks, the same validation metrics.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { Screen } from '../../src/geometry/screen.js';
import { eulerAnglesDeg } from '../../src/geometry/head_pose.js';
import { GazePipeline } from '../../src/tracker/pipeline.js';
import { CalibrationCollector } from '../../src/tracker/calibration.js';
import { validationMetrics } from '../../src/tracker/metrics.js';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
const V = JSON.parse(fs.readFileSync(path.join(root, 'tests', 'tracker', 'vectors', 'pipeline.json'), 'utf8'));
const TOL = 1e-9;

function near(a, b, what) {
  if (a === null || b === null) return assert.equal(a, b, what);
  assert.ok(Math.abs(a - b) <= TOL * Math.max(1, Math.abs(b)), `${what}: ${a} vs ${b}`);
}

const screen = new Screen({ widthCm: V.screen.width_cm, heightCm: V.screen.height_cm, widthPx: V.screen.width_px, heightPx: V.screen.height_px, cameraOffsetCm: V.screen.camera_offset_cm });

function runJs() {
  const s = V.smoothing, f = V.fixation, c = V.calibration;
  const pipe = new GazePipeline(screen, {
    smoothing: { minCutoffHz: s.min_cutoff_hz, beta: s.beta, dCutoffHz: s.d_cutoff_hz, resetAfterMs: s.reset_after_ms },
    fixation: { velocityThresholdDegS: f.velocity_threshold_deg_s, minDurationMs: f.min_duration_ms, maxGapMs: f.max_gap_ms, defaultDistanceCm: f.default_distance_cm },
  });
  const coll = new CalibrationCollector({ maxHeadSpeedCmS: c.max_head_speed_cm_s, maxHeadRotDegS: c.max_head_rot_deg_s, maxSamplesPerPoint: c.max_samples_per_point });
  const samples = [], events = [], still = [];
  for (const fr of V.frames) {
    const r = pipe.step(fr.t, { status: fr.status, eyeState: fr.eye_state, ear: fr.ear, R: fr.R, faceOriginCm: fr.face_origin_cm }, fr.raw_pog);
    samples.push(r.sample);
    events.push(...r.events);
    still.push(coll.addFrame({
      t: fr.t, usable: r.sample.state === 'ok' || r.sample.state === 'uncalibrated',
      faceOriginCm: fr.face_origin_cm, anglesDeg: fr.R ? eulerAnglesDeg(fr.R) : null,
    }).still);
  }
  return { samples, events, still, coll };
}

test('samples and fixation events match Python', () => {
  const js = runJs();
  const py = V.expected;
  assert.equal(js.samples.length, py.samples.length);
  js.samples.forEach((s, i) => {
    const p = py.samples[i];
    assert.equal(s.state, p.state, `state of frame ${i}`);
    assert.equal(s.fixationId, p.fixation_id, `fixation id of frame ${i}`);
    for (const [a, b] of [['x', 'x'], ['y', 'y'], ['xPx', 'x_px'], ['yPx', 'y_px'], ['confidence', 'confidence'], ['faceDistanceCm', 'face_distance_cm']]) {
      near(s[a], p[b], `${a} of frame ${i}`);
    }
    near(s.headPose ? s.headPose.yawDeg : null, p.yaw_deg, `yaw of frame ${i}`);
  });
  assert.equal(js.events.length, py.events.length);
  assert.ok(py.events.length >= 10, 'the vectors exercise fixations');
  js.events.forEach((e, i) => {
    const p = py.events[i];
    assert.deepEqual([e.type, e.id, e.samples], [p.type, p.id, p.samples], `event ${i}`);
    for (const [a, b] of [['t', 't'], ['startMs', 'start_ms'], ['durationMs', 'duration_ms'], ['x', 'x'], ['y', 'y']]) near(e[a], p[b], `event ${i} ${a}`);
  });
  const states = new Set(js.samples.map((s) => s.state));
  assert.deepEqual([...states].sort(), ['blink', 'noFace', 'ok', 'uncalibrated']);
});

test('calibration stillness, window picks and validation metrics match Python', () => {
  const js = runJs();
  assert.deepEqual(js.still, V.expected.still);
  V.expected.windows.forEach(([a, b], i) => assert.deepEqual(js.coll.samplesIn(a, b).map((r) => r.t), V.expected.picks[i]));
  const report = validationMetrics(V.expected.validation_windows.map(([target, a, b]) => ({ target, samples: js.samples.slice(a, b) })), screen);
  const py = V.expected.validation;
  report.points.forEach((r, i) => {
    const p = py.points[i];
    assert.equal(r.valid, p.valid);
    near(r.dataLossPct, p.data_loss_pct, 'data loss');
    for (const k of ['accuracy', 'precision']) for (const u of ['cm', 'deg', 'px']) near(r[k][u], p[k][u], `${k}.${u} of point ${i}`);
  });
  for (const k of ['accuracy', 'precision']) for (const u of ['cm', 'deg', 'px']) near(report.overall[k][u], py.overall[k][u], `overall ${k}.${u}`);
  near(report.overall.dataLossPct, py.overall.data_loss_pct, 'overall data loss');
});
