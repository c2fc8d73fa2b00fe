// The demo page (web/public/index.html): camera -> landmarks -> geometry core -> drawings.
// Query parameters: ?focal=PX (real focal length in pixels; otherwise a 60 deg horizontal FOV is
// assumed), ?assets=URL (face_mesh asset base), ?task=URL (tasks-vision .task model).

import { createFaceLandmarker } from '../landmarks.js';
import { Intrinsics } from '../geometry/camera.js';
import { FaceModel } from '../geometry/face_model.js';
import { FrameGeometry } from '../geometry/frame.js';
import { eulerAnglesDeg } from '../geometry/head_pose.js';
import { eyePatchCornersCm, patchToRGBA } from '../geometry/eye_patch.js';
import { NUM_LANDMARKS } from '../landmark_ids.js';
import { cameraErrorMessage, startCamera } from './camera.js';

const $ = (id) => /** @type {any} */ (document.getElementById(id));
const statusEl = $('status');

/** State the browser tests (and curious developers) can read. */
const demo = {
  state: 'idle',
  frames: 0,
  landmarkCount: 0,
  numFaces: 0,
  geometryStatus: null,
  errorCode: null,
  lastPose: null,
};
/** @type {any} */ (window).webeyetrackDemo = demo;

function setStatus(state, message, code = null) {
  demo.state = state;
  demo.errorCode = code;
  statusEl.dataset.state = state;
  if (code) statusEl.dataset.code = code;
  else delete statusEl.dataset.code;
  statusEl.textContent = message;
}

const fmt = (v, d = 1) => (Number.isFinite(v) ? v.toFixed(d) : '–');

function drawOverlay(ctx, lm, features, intr) {
  const { width, height } = ctx.canvas;
  ctx.clearRect(0, 0, width, height);
  if (!lm) return;
  ctx.fillStyle = 'rgba(0, 255, 128, 0.8)';
  for (let i = 0; i < 468; i++) ctx.fillRect(lm[3 * i] - 1, lm[3 * i + 1] - 1, 2, 2);
  ctx.fillStyle = 'rgba(255, 64, 64, 0.95)';
  for (let i = 468; i < NUM_LANDMARKS; i++) ctx.fillRect(lm[3 * i] - 1.5, lm[3 * i + 1] - 1.5, 3, 3);
  if (features?.status !== 'ok') return;
  const recon = features.recon;
  // The eye-patch rectangle in the face plane, projected.
  const corners = intr.project(eyePatchCornersCm(recon).flat());
  ctx.strokeStyle = 'rgba(255, 220, 0, 0.9)';
  ctx.lineWidth = 2;
  ctx.beginPath();
  for (let k = 0; k < 4; k++) ctx[k ? 'lineTo' : 'moveTo'](corners[2 * k], corners[2 * k + 1]);
  ctx.closePath();
  ctx.stroke();
  // Head axes (x red, y green, z blue), 5 cm from the face origin.
  const o = recon.faceOriginCm;
  const R = recon.R;
  const pts = [o];
  for (let a = 0; a < 3; a++) pts.push([0, 1, 2].map((k) => o[k] + 5 * R[k][a]));
  const p = intr.project(pts.flat());
  ['#f33', '#3f3', '#39f'].forEach((color, a) => {
    ctx.strokeStyle = color;
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(p[2 * (a + 1)], p[2 * (a + 1) + 1]);
    ctx.stroke();
  });
}

function showReadouts(lm, features, ms) {
  $('landmark-count').textContent = lm ? String(lm.length / 3) : '0';
  $('face-count').textContent = String(features?.numFaces ?? 0);
  $('timing').textContent = `landmarks ${fmt(ms.landmarks, 0)} ms, geometry ${fmt(ms.geometry, 1)} ms`;
  if (features?.ear) {
    $('ear').textContent = `${fmt(features.ear[0], 3)} / ${fmt(features.ear[1], 3)}`;
    $('eye-state').textContent = features.eyeState;
  } else {
    $('ear').textContent = '–';
    $('eye-state').textContent = '–';
  }
  if (features?.status === 'ok') {
    const [yaw, pitch, roll] = eulerAnglesDeg(features.recon.R);
    demo.lastPose = { yaw, pitch, roll, distanceCm: features.recon.distanceCm, faceWidthCm: features.recon.faceWidthCm };
    $('pose').textContent = `${fmt(yaw)}° / ${fmt(pitch)}° / ${fmt(roll)}°`;
    $('distance').textContent = `${fmt(features.recon.distanceCm)} cm`;
    $('face-width').textContent = `${fmt(features.recon.faceWidthCm)} cm`;
  } else {
    $('pose').textContent = '–';
    $('distance').textContent = '–';
    $('face-width').textContent = '–';
  }
}

async function main() {
  const params = new URLSearchParams(location.search);
  const video = $('video');
  const overlay = $('overlay');
  const patchCanvas = $('patch');
  setStatus('camera', 'Asking for camera access… (allow it in the browser prompt)');
  try {
    await startCamera(video);
  } catch (err) {
    const { code, message } = cameraErrorMessage(err);
    setStatus('error', message, code);
    return;
  }
  const width = video.videoWidth, height = video.videoHeight;
  overlay.width = width;
  overlay.height = height;
  const frameCanvas = new OffscreenCanvas(width, height);
  const frameCtx = frameCanvas.getContext('2d', { willReadFrequently: true });
  const overlayCtx = overlay.getContext('2d');
  const patchCtx = patchCanvas.getContext('2d');

  setStatus('loading', 'Loading the face model…');
  const focal = Number(params.get('focal'));
  const intr = focal > 0 ? Intrinsics.fromFocal(width, height, focal) : Intrinsics.fromFov(width, height);
  let landmarker, faceModel;
  try {
    [landmarker, faceModel] = await Promise.all([
      createFaceLandmarker({ assetBase: params.get('assets') || undefined, taskModelUrl: params.get('task') || null }),
      FaceModel.load(),
    ]);
  } catch (err) {
    setStatus('error', `Could not load the face model: ${err.message}`, 'assets');
    return;
  }
  const geometry = new FrameGeometry(intr, faceModel);
  setStatus('no-face', 'Looking for a face…');

  const step = async () => {
    frameCtx.drawImage(video, 0, 0, width, height);
    const t0 = performance.now();
    const lm = await landmarker.detect(frameCanvas);
    const t1 = performance.now();
    let features;
    if (lm.facePresent) {
      const image = frameCtx.getImageData(0, 0, width, height);
      features = geometry.process(lm.landmarksPx, image, lm.numFaces);
    } else {
      features = geometry.process(null);
    }
    const t2 = performance.now();
    demo.frames += 1;
    demo.landmarkCount = lm.facePresent ? lm.landmarksPx.length / 3 : 0;
    demo.numFaces = lm.numFaces;
    demo.geometryStatus = features.status;
    drawOverlay(overlayCtx, lm.landmarksPx, features, intr);
    showReadouts(lm.landmarksPx, features, { landmarks: t1 - t0, geometry: t2 - t1 });
    if (features.eyePatch) patchCtx.putImageData(new ImageData(patchToRGBA(features.eyePatch), 512, 128), 0, 0);
    if (!lm.facePresent) setStatus('no-face', 'No face found: face the camera in good light.');
    else if (features.status === 'too_small') setStatus('too-small', `Face too small to measure, move closer (${features.message}).`);
    else {
      const many = lm.numFaces > 1 ? ` (${lm.numFaces} faces, using the largest)` : '';
      setStatus('tracking', `Tracking${many}.`);
    }
  };

  const loop = async () => {
    try {
      await step();
    } catch (err) {
      setStatus('error', `Tracking stopped: ${err.message}`, 'runtime');
      return;
    }
    requestAnimationFrame(loop);
  };
  loop();
}

main();
