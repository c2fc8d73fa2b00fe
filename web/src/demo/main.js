// The demo app at / (web/public/index.html): camera permission flow, face-positioning guide,
// geometry view (landmarks, head pose, EAR, eye patch), and, when a BlazeGaze model is served,
// 9-point calibration, validation report, live gaze dot and heatmap, with the calibration kept in
// IndexedDB so that a reload restores it.
//
// Everything drawn comes from the tracker's results (onResult with the `features` option: the
// landmarks, pose, eye state and eye patch the tracker worker measured on that very frame), so the
// page runs no geometry and loads no face model of its own.
//
// Query parameters (all optional):
//   ?model=URL       BlazeGaze export directory [/models/blazegaze/]; its model_card.json is probed first
//   ?focal=PX        camera focal length in px [from a 60 deg horizontal field of view]
//   ?assets=URL      @mediapipe/face_mesh asset base [/vendor/face_mesh/]
//   ?screenCm=WxH    physical screen size in cm [34x19]
//   ?dotMs=MS, ?settleMs=MS     calibration / validation dot timing [the tracker's defaults]
//   ?headSpeed=CM_S, ?headRot=DEG_S   stillness limits for calibration samples [the tracker's defaults]
//   ?user=ID         IndexedDB user key [default]

import { WebEyeTrack } from '../tracker/web_eye_track.js';
import { Intrinsics } from '../geometry/camera.js';
import { patchToRGBA } from '../geometry/eye_patch.js';
import { NUM_LANDMARKS } from '../landmark_ids.js';
import { cameraErrorMessage, startCamera } from './camera.js';
import { adviseFacePosition, GUIDE_DEFAULTS, landmarkBox } from './guide.js';
import { GazeHeatmap } from './heatmap.js';
import { renderValidationReport } from './report.js';

const $ = (id) => /** @type {any} */ (document.getElementById(id));
const statusEl = $('status');

/** State the browser tests (and curious developers) can read (plain data only). */
const demo = {
  state: 'idle',
  frames: 0,
  landmarkCount: 0,
  numFaces: 0,
  geometryStatus: null,
  errorCode: null,
  lastPose: null,
  /** {code, message} of the positioning guide */
  guide: null,
  luma: null,
  /** 'loading' | 'ok' | 'missing' | 'failed' */
  model: 'loading',
  modelMessage: null,
  testFixture: false,
  /** counts of GazeSample states */
  samples: { ok: 0, blink: 0, noFace: 0, uncalibrated: 0 },
  gazeState: null,
  /** 'none' | 'restored' | 'running' | 'done' | 'failed' */
  calibration: 'none',
  calibrationMessage: null,
  validation: null,
  heatmap: { visible: false, total: 0 },
  /** the last frame's LoopTimings (per-stage ms, latency p50 / p95, dropped) */
  timings: null,
};
/** @type {any} */ (window).webeyetrackDemo = demo;

function setStatus(state, message, code = null) {
  demo.state = state;
  demo.errorCode = code;
  statusEl.dataset.state = state;
  if (code) statusEl.dataset.code = code;
  else delete statusEl.dataset.code;
  if (statusEl.textContent !== message) statusEl.textContent = message;
}

function setGuide(advice) {
  demo.guide = advice;
  const el = $('guide');
  el.dataset.code = advice.code;
  if (el.textContent !== advice.message) el.textContent = advice.message;
}

const fmt = (v, d = 1) => (Number.isFinite(v) ? v.toFixed(d) : '–');

/**
 * Is a BlazeGaze model served at `url`? GETs its model_card.json.
 * @returns {Promise<{available: boolean, card: any, reason: string | null}>}
 */
async function probeModel(url) {
  const cardUrl = new URL('model_card.json', new URL(url, location.href)).href;
  try {
    const res = await fetch(cardUrl, { cache: 'no-store' });
    if (!res.ok) return { available: false, card: null, reason: `GET ${new URL(cardUrl).pathname} answered HTTP ${res.status}` };
    return { available: true, card: await res.json(), reason: null };
  } catch (err) {
    return { available: false, card: null, reason: `GET ${new URL(cardUrl).pathname} failed: ${err?.message ?? err}` };
  }
}

/** Oval where the face should be: centred, the width of a face at about 60 cm. */
function drawGuideOval(ctx, intr, good) {
  const rx = (intr.fx * 15) / 60 / 2 * 1.25;
  const ry = rx * 1.35;
  ctx.save();
  ctx.strokeStyle = good ? 'rgba(40, 220, 90, 0.95)' : 'rgba(255, 170, 0, 0.95)';
  ctx.setLineDash([10, 8]);
  ctx.lineWidth = 3;
  ctx.beginPath();
  ctx.ellipse(intr.cx, intr.cy, rx, ry, 0, 0, 2 * Math.PI);
  ctx.stroke();
  ctx.restore();
}

/** @param {import('../tracker/result.js').ResultFeatures} features */
function drawOverlay(ctx, features, intr, good) {
  const lm = features.landmarksPx;
  const { width, height } = ctx.canvas;
  ctx.clearRect(0, 0, width, height);
  drawGuideOval(ctx, intr, good);
  if (!lm) return;
  ctx.fillStyle = 'rgba(0, 255, 128, 0.8)';
  for (let i = 0; i < 468; i++) ctx.fillRect(lm[3 * i] - 1, lm[3 * i + 1] - 1, 2, 2);
  ctx.fillStyle = 'rgba(255, 64, 64, 0.95)';
  for (let i = 468; i < NUM_LANDMARKS; i++) ctx.fillRect(lm[3 * i] - 1.5, lm[3 * i + 1] - 1.5, 3, 3);
  if (features.status !== 'ok') return;
  // The eye-patch rectangle in the face plane, projected (by the tracker).
  const corners = features.eyePatchCornersPx;
  ctx.strokeStyle = 'rgba(255, 220, 0, 0.9)';
  ctx.lineWidth = 2;
  ctx.beginPath();
  for (let k = 0; k < 4; k++) ctx[k ? 'lineTo' : 'moveTo'](corners[2 * k], corners[2 * k + 1]);
  ctx.closePath();
  ctx.stroke();
  // Head axes (x red, y green, z blue), 5 cm from the face origin.
  const o = features.faceOriginCm;
  const R = features.R; // row-major
  const pts = [o];
  for (let a = 0; a < 3; a++) pts.push([0, 1, 2].map((k) => o[k] + 5 * R[3 * k + a]));
  const p = intr.project(pts.flat());
  ['#f33', '#3f3', '#39f'].forEach((color, a) => {
    ctx.strokeStyle = color;
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(p[2 * (a + 1)], p[2 * (a + 1) + 1]);
    ctx.stroke();
  });
}

/** @param {import('../tracker/result.js').ResultFeatures} features @param {import('../tracker/sample.js').GazeSample} sample */
function showReadouts(features, sample, ms) {
  const lm = features.landmarksPx;
  $('landmark-count').textContent = lm ? String(lm.length / 3) : '0';
  $('face-count').textContent = String(features.numFaces ?? 0);
  $('timing').textContent = ms;
  if (features.ear) {
    $('ear').textContent = `${fmt(features.ear[0], 3)} / ${fmt(features.ear[1], 3)}`;
    $('eye-state').textContent = features.eyeState;
  } else {
    $('ear').textContent = '–';
    $('eye-state').textContent = '–';
  }
  if (features.status === 'ok' && sample.headPose) {
    const { yawDeg: yaw, pitchDeg: pitch, rollDeg: roll } = sample.headPose;
    demo.lastPose = { yaw, pitch, roll, distanceCm: features.distanceCm, faceWidthCm: features.faceWidthCm };
    $('pose').textContent = `${fmt(yaw)}° / ${fmt(pitch)}° / ${fmt(roll)}°`;
    $('distance').textContent = `${fmt(features.distanceCm)} cm`;
    $('face-width').textContent = `${fmt(features.faceWidthCm)} cm`;
  } else {
    $('pose').textContent = '–';
    $('distance').textContent = '–';
    $('face-width').textContent = '–';
  }
}

/** Enable / disable the gaze controls, with the reason shown next to them. */
function setControls({ calibrate, validate, forget, heatmap }, reason) {
  $('calibrate').disabled = !calibrate;
  $('validate').disabled = !validate;
  $('forget').disabled = !forget;
  $('heatmap-toggle').disabled = !heatmap;
  const el = $('controls-reason');
  el.textContent = reason ?? '';
  el.hidden = !reason;
  for (const id of ['calibrate', 'validate', 'forget', 'heatmap-toggle']) $(id).title = $(id).disabled ? (reason ?? '') : '';
}

function showModelStatus(state, message) {
  demo.model = state;
  demo.modelMessage = message;
  const el = $('model-status');
  el.dataset.state = state;
  el.textContent = message;
}

function numberParam(params, name) {
  const v = Number(params.get(name));
  return params.has(name) && Number.isFinite(v) && v > 0 ? v : undefined;
}

async function main() {
  const params = new URLSearchParams(location.search);
  const video = $('video');
  const overlay = $('overlay');
  const patchCtx = $('patch').getContext('2d');
  const dot = $('gaze-dot');
  const heatmap = new GazeHeatmap($('heatmap'));
  setControls({}, 'Waiting for the camera…');

  setStatus('camera', 'Asking for camera access… (allow it in the browser prompt)');
  try {
    await startCamera(video);
  } catch (err) {
    const { code, message } = cameraErrorMessage(err);
    setStatus('error', message, code);
    setControls({}, 'The camera is needed for eye tracking.');
    showModelStatus('idle', '');
    return;
  }
  const width = video.videoWidth, height = video.videoHeight;
  overlay.width = width;
  overlay.height = height;
  const overlayCtx = overlay.getContext('2d');

  setStatus('loading', 'Loading the face model…');
  const focal = numberParam(params, 'focal');
  const intr = focal ? Intrinsics.fromFocal(width, height, focal) : Intrinsics.fromFov(width, height);
  const modelUrl = params.get('model') || '/models/blazegaze/';
  showModelStatus('loading', 'Looking for the gaze model…');
  const probe = await probeModel(modelUrl);
  const [wCm, hCm] = (params.get('screenCm') || '').split('x').map(Number);
  const options = {
    modelUrl: probe.available ? modelUrl : null,
    faceMeshBase: params.get('assets') || undefined,
    focalPx: focal ?? null,
    features: true, // the results carry what the page draws
    userId: params.get('user') || undefined,
    screen: wCm > 0 && hCm > 0 ? { widthCm: wCm, heightCm: hCm } : undefined,
    calibration: {
      ...(numberParam(params, 'headSpeed') ? { maxHeadSpeedCmS: numberParam(params, 'headSpeed') } : {}),
      ...(numberParam(params, 'headRot') ? { maxHeadRotDegS: numberParam(params, 'headRot') } : {}),
    },
  };
  const dots = { dotMs: numberParam(params, 'dotMs'), settleMs: numberParam(params, 'settleMs') };

  let tracker;
  let modelError = probe.available ? null : probe.reason;
  try {
    tracker = await WebEyeTrack.create(options);
  } catch (err) {
    if (!probe.available) {
      setStatus('error', `Could not load the face model: ${err.message}`, 'assets');
      return;
    }
    // The model card was there but the model did not load: keep the geometry view without it.
    modelError = `the model at ${modelUrl} did not load (${err.message})`;
    try {
      tracker = await WebEyeTrack.create({ ...options, modelUrl: null });
    } catch (err2) {
      setStatus('error', `Could not load the face model: ${err2.message}`, 'assets');
      return;
    }
  }
  const hasModel = Boolean(tracker.info.model);
  if (hasModel) {
    demo.testFixture = tracker.info.model.testFixture;
    showModelStatus('ok', demo.testFixture
      ? `Gaze model: ${tracker.info.model.name}. Warning: a TEST FIXTURE (random weights), not a trained model: its gaze points and validation figures are meaningless.`
      : `Gaze model: ${tracker.info.model.name} (${tracker.info.backend} backend).`);
    if (demo.testFixture) $('model-status').dataset.state = 'fixture';
  } else {
    showModelStatus(probe.available ? 'failed' : 'missing',
      `No gaze model is available (${modelError}). Face tracking below still works; gaze, calibration and validation need a trained BlazeGaze model exported to models_tfjs/blazegaze/.`);
  }
  /** @type {any} */ (window).webeyetrackDemoTracker = tracker;

  // Every result the tracker delivers is drawn here (no second MediaPipe, no second geometry).
  tracker.onResult((result, timings) => {
    try {
      onResult(result, timings);
    } catch (err) {
      console.error('demo drawing failed:', err);
    }
  });

  /** @param {import('../tracker/result.js').TrackerResult} result @param {import('../tracker/frame_loop.js').LoopTimings} timings */
  function onResult(result, timings) {
    const features = /** @type {import('../tracker/result.js').ResultFeatures} */ (result.features);
    const lm = features.landmarksPx;
    const facePresent = features.status !== 'no_face';
    let centre = null;
    if (lm) {
      const box = landmarkBox(lm);
      centre = [(box.u0 + box.u1) / 2 / width, (box.v0 + box.v1) / 2 / height];
    }
    demo.frames += 1;
    demo.landmarkCount = lm ? lm.length / 3 : 0;
    demo.numFaces = features.numFaces;
    demo.geometryStatus = features.status;
    demo.luma = features.faceLuma;
    demo.timings = timings;
    const advice = adviseFacePosition({
      facePresent,
      measured: features.status === 'ok',
      distanceCm: features.status === 'ok' ? features.distanceCm : null,
      luma: features.faceLuma,
      centre,
    }, GUIDE_DEFAULTS);
    setGuide(advice);
    drawOverlay(overlayCtx, features, intr, advice.code === 'good');
    const lat = timings.latency;
    showReadouts(features, result.sample, `landmarks ${fmt(timings.landmarks, 0)} ms, tracker ${fmt(timings.worker, 1)} ms, latency ${fmt(lat.p50, 0)} / ${fmt(lat.p95, 0)} ms (p50 / p95), ${fmt(tracker.fps, 1)} fps, ${tracker.dropped} dropped`);
    if (features.eyePatch) patchCtx.putImageData(new ImageData(patchToRGBA(features.eyePatch), 512, 128), 0, 0);
    if (!facePresent) setStatus('no-face', 'No face found: face the camera in good light.');
    else if (features.status === 'too_small') setStatus('too-small', `Face too small to measure, move closer (${features.message}).`);
    else {
      const many = features.numFaces > 1 ? ` (${features.numFaces} faces, using the largest)` : '';
      setStatus('tracking', `Tracking${many}.`);
    }
  }

  let heatmapDirty = false;
  tracker.onGaze((s) => {
    demo.samples[s.state] = (demo.samples[s.state] ?? 0) + 1;
    demo.gazeState = s.state;
    // The dot only for real gaze: nothing at all for blink / noFace / uncalibrated.
    if (s.state === 'ok') {
      dot.style.left = `${(s.x + 0.5) * innerWidth}px`;
      dot.style.top = `${(s.y + 0.5) * innerHeight}px`;
      dot.hidden = false;
      heatmap.add(s.x, s.y);
      demo.heatmap.total = heatmap.total;
      heatmapDirty = true;
    } else {
      dot.hidden = true;
    }
    const labels = { ok: 'gaze', blink: 'blink (eyes closed)', noFace: 'no face', uncalibrated: hasModel ? 'not calibrated' : 'no gaze model' };
    $('gaze-state').textContent = s.state === 'ok'
      ? `(${fmt(s.x, 2)}, ${fmt(s.y, 2)}), confidence ${fmt(s.confidence, 2)}${s.fixationId !== null ? `, fixation #${s.fixationId}` : ''}`
      : labels[s.state];
  });
  setInterval(() => {
    if (heatmapDirty && heatmap.visible) heatmap.draw();
    heatmapDirty = false;
  }, 250);

  const calStatus = (text) => {
    demo.calibrationMessage = text;
    $('calibration-status').textContent = text;
  };
  const calibrated = () => demo.calibration === 'done' || demo.calibration === 'restored';
  const refreshControls = () => {
    if (!hasModel) return setControls({}, 'Calibration, validation and the heatmap need a gaze model (see above).');
    if (demo.calibration === 'running') return setControls({}, 'Calibration or validation in progress…');
    if (!calibrated()) return setControls({ calibrate: true }, 'Calibrate first: validation and the heatmap need a calibrated tracker.');
    return setControls({ calibrate: true, validate: true, forget: true, heatmap: true }, null);
  };

  setStatus('no-face', 'Looking for a face…');
  try {
    await tracker.start(video);
  } catch (err) {
    setStatus('error', `Tracking could not start: ${err.message}`, 'runtime');
    return;
  }
  if (hasModel) {
    try {
      if (await tracker.loadCalibration()) {
        demo.calibration = 'restored';
        calStatus('Calibration restored from this browser (saved earlier). Recalibrate if you moved the camera or changed seat.');
      } else {
        calStatus('Not calibrated yet: sit about 60 cm from the screen, then press “Calibrate (9 points)” and look at each dot until it moves.');
      }
    } catch (err) {
      calStatus(`Saved calibration could not be read: ${err.message}`);
    }
  } else {
    calStatus('Calibration is unavailable without a gaze model.');
  }
  refreshControls();

  $('calibrate').addEventListener('click', async () => {
    demo.calibration = 'running';
    refreshControls();
    calStatus('Calibrating: look at each dot until it moves.');
    try {
      const r = await tracker.calibrate({ points: 9, ...dots });
      const n = r.points.reduce((s, p) => s + p.samples, 0);
      await tracker.saveCalibration();
      demo.calibration = 'done';
      heatmap.clear();
      calStatus(`Calibrated on 9 points (${n} samples; personalised in ${fmt(r.adapt.ms, 0)} ms) and saved in this browser. Press “Validate” to measure the accuracy.`);
    } catch (err) {
      // calibrate() starts from the shipped head: a failed run leaves the tracker uncalibrated.
      demo.calibration = 'none';
      calStatus(`Calibration failed: ${err.message}. Check the face guide above and try again.`);
      demo.calibrationError = err.message;
    }
    refreshControls();
  });

  $('validate').addEventListener('click', async () => {
    const previous = demo.calibration;
    demo.calibration = 'running';
    refreshControls();
    calStatus('Validating: look at each dot until it moves.');
    try {
      const report = await tracker.validate({ points: 5, ...dots });
      demo.validation = report;
      renderValidationReport($('report-table'), report);
      $('report').hidden = false;
      const o = report.overall;
      calStatus(`Validation done: accuracy ${fmt(o.accuracy.deg, 2)}° (${fmt(o.accuracy.cm, 2)} cm), precision ${fmt(o.precision.deg, 2)}°, data loss ${fmt(o.dataLossPct, 1)} %.`);
    } catch (err) {
      calStatus(`Validation failed: ${err.message}`);
    }
    demo.calibration = previous;
    refreshControls();
  });

  $('forget').addEventListener('click', async () => {
    await tracker.clearCalibration();
    await tracker.resetCalibration();
    demo.calibration = 'none';
    heatmap.clear();
    calStatus('Calibration forgotten (also removed from this browser).');
    refreshControls();
  });

  $('heatmap-toggle').addEventListener('click', () => {
    heatmap.setVisible(!heatmap.visible);
    demo.heatmap.visible = heatmap.visible;
    $('heatmap-toggle').setAttribute('aria-pressed', String(heatmap.visible));
    $('heatmap-toggle').textContent = heatmap.visible ? 'Hide heatmap' : 'Show heatmap';
  });
}

main();
