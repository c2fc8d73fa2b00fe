// What the experiment-software integrations (the WebGazer drop-in, the jsPsych extension and
// plugins) share: gaze in page coordinates, the face-position preview, the gaze dot.
//
// Page coordinates: CSS px of the viewport, from its top-left (as MouseEvent clientX / clientY and
// getBoundingClientRect). The tracker's calibration targets are the viewport's normalised
// coordinates (addCalibrationPoint / addClick take clientX / innerWidth - 0.5), so a calibrated
// tracker's normalised answer maps back onto the viewport the same way.

import { adviseFacePosition, GUIDE_DEFAULTS, landmarkBox } from '../demo/guide.js';

/**
 * A GazeSample in page px of the viewport; null unless its state is 'ok'.
 * @param {import('../tracker/sample.js').GazeSample | null} s
 * @param {{innerWidth: number, innerHeight: number}} [win=window]
 * @returns {{x: number, y: number} | null}
 */
export function pagePoint(s, win = globalThis.window) {
  if (!s || s.state !== 'ok' || s.x === null || s.y === null) return null;
  return { x: (s.x + 0.5) * win.innerWidth, y: (s.y + 0.5) * win.innerHeight };
}

/**
 * A page point (clientX, clientY) as the tracker's normalised target.
 * @param {number} x @param {number} y
 * @param {{innerWidth: number, innerHeight: number}} [win=window]
 * @returns {[number, number]}
 */
export function pageToNorm(x, y, win = globalThis.window) {
  return [x / win.innerWidth - 0.5, y / win.innerHeight - 0.5];
}

/**
 * The positioning guide's advice for one frame's result (the tracker needs `features: true`).
 * @param {import('../tracker/result.js').TrackerResult} r
 * @param {number} width  the camera image's size, px
 * @param {number} height
 * @returns {import('../demo/guide.js').GuideAdvice}
 */
export function adviceFor(r, width, height) {
  const f = r.features;
  if (!f) return { code: 'no-face', message: 'Starting the camera...' };
  const lm = f.landmarksPx;
  let centre = null;
  if (lm && width && height) {
    const box = landmarkBox(lm);
    centre = [(box.u0 + box.u1) / 2 / width, (box.v0 + box.v1) / 2 / height];
  }
  return adviseFacePosition({
    facePresent: Boolean(lm), measured: f.status === 'ok', distanceCm: f.status === 'ok' ? f.distanceCm : null,
    luma: f.faceLuma ?? null, centre,
  }, GUIDE_DEFAULTS);
}

/**
 * Face-position preview: the camera image (mirrored), the face's box (green when the guide says
 * the position is good, red otherwise) and the guide's message. Element ids are given by the
 * caller (the WebGazer drop-in uses WebGazer's, which jsPsych's webgazer plugins look for).
 */
export class FacePreview {
  /**
   * @param {import('../tracker/web_eye_track.js').WebEyeTrack} tracker  started, with `features: true`
   * @param {{container?: HTMLElement, ids?: {root?: string, video?: string, box?: string, overlay?: string, message?: string},
   *          width?: number, fixed?: boolean}} [opts]  fixed: a fixed-position panel at the top left [true]
   */
  constructor(tracker, { container = undefined, ids = {}, width = 320, fixed = true } = {}) {
    const doc = document;
    this.tracker = tracker;
    this.advice = /** @type {import('../demo/guide.js').GuideAdvice} */ ({ code: 'no-face', message: '' });
    this.root = doc.createElement('div');
    if (ids.root) this.root.id = ids.root;
    const vw = tracker.video?.videoWidth || 640, vh = tracker.video?.videoHeight || 480;
    const height = Math.round((width * vh) / vw);
    this.root.style.cssText = `${fixed ? 'position: fixed; top: 0; left: 0; z-index: 2147483646;' : 'position: relative; margin: 0 auto;'} width: ${width}px; height: ${height}px; background: #000;`;
    this.video = doc.createElement('video');
    if (ids.video) this.video.id = ids.video;
    this.video.muted = true;
    this.video.playsInline = true;
    this.video.autoplay = true;
    this.video.style.cssText = `width: ${width}px; height: ${height}px; transform: scaleX(-1); display: block;`;
    if (tracker.video?.srcObject) this.video.srcObject = tracker.video.srcObject;
    this.overlay = doc.createElement('canvas');
    if (ids.overlay) this.overlay.id = ids.overlay;
    this.overlay.width = width;
    this.overlay.height = height;
    this.overlay.style.cssText = `position: absolute; top: 0; left: 0; width: ${width}px; height: ${height}px; transform: scaleX(-1);`;
    this.box = doc.createElement('div');
    if (ids.box) this.box.id = ids.box;
    this.box.style.cssText = 'position: absolute; border: 3px solid red; box-sizing: border-box; pointer-events: none;';
    this.message = doc.createElement('div');
    if (ids.message) this.message.id = ids.message;
    this.message.style.cssText = `position: absolute; top: ${height}px; left: 0; width: ${width}px; font: 14px/1.3 sans-serif; color: #fff; background: rgba(0,0,0,0.75); padding: 4px; box-sizing: border-box;`;
    this.root.append(this.video, this.overlay, this.box, this.message);
    (container ?? doc.body).appendChild(this.root);
    this.scale = width / vw;
    this.off = tracker.onResult((r) => this._update(r));
  }

  /** @param {import('../tracker/result.js').TrackerResult} r */
  _update(r) {
    this.advice = adviceFor(r, this.tracker.video?.videoWidth ?? 0, this.tracker.video?.videoHeight ?? 0);
    const good = this.advice.code === 'good';
    this.message.textContent = this.advice.message;
    const lm = r.features?.landmarksPx;
    const ctx = this.overlay.getContext('2d');
    ctx.clearRect(0, 0, this.overlay.width, this.overlay.height);
    if (lm) {
      const b = landmarkBox(lm), s = this.scale, w = this.overlay.width;
      // The image is shown mirrored: a box at u on the image is at w - u on the screen.
      Object.assign(this.box.style, { left: `${w - b.u1 * s}px`, top: `${b.v0 * s}px`, width: `${(b.u1 - b.u0) * s}px`, height: `${(b.v1 - b.v0) * s}px`, display: '' });
      ctx.fillStyle = good ? '#3c3' : '#f80';
      for (let i = 0; i < lm.length; i += 3 * 4) ctx.fillRect(lm[i] * s - 0.75, lm[i + 1] * s - 0.75, 1.5, 1.5);
    } else {
      this.box.style.display = 'none';
    }
    // Set only on a change (jsPsych's init-camera plugin watches this attribute).
    const colour = good ? 'green' : 'red';
    if (this.box.style.borderColor !== colour) this.box.style.borderColor = colour;
  }

  /** @param {{video?: boolean, box?: boolean, overlay?: boolean}} parts */
  show({ video, box, overlay }) {
    if (video !== undefined) this.root.style.display = video ? '' : 'none';
    if (box !== undefined) this.box.style.visibility = box ? '' : 'hidden';
    if (overlay !== undefined) this.overlay.style.visibility = overlay ? '' : 'hidden';
  }

  remove() {
    this.off();
    this.video.srcObject = null;
    this.root.remove();
  }
}

/** A fixed dot that follows the gaze (hidden while there is no 'ok' sample). */
export class GazeDot {
  /** @param {string} [id] */
  constructor(id = undefined) {
    this.el = document.createElement('div');
    if (id) this.el.id = id;
    this.el.style.cssText = 'position: fixed; z-index: 2147483647; width: 10px; height: 10px; margin: -5px 0 0 -5px; border-radius: 50%; background: red; opacity: 0.7; pointer-events: none; display: none; left: 0; top: 0;';
    document.body.appendChild(this.el);
    this.enabled = true;
  }

  /** @param {{x: number, y: number} | null} p  page px */
  move(p) {
    if (!p || !this.enabled) {
      this.el.style.display = 'none';
      return;
    }
    this.el.style.display = 'block';
    this.el.style.left = `${p.x}px`;
    this.el.style.top = `${p.y}px`;
  }

  remove() {
    this.el.remove();
  }
}
