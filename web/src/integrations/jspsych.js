// jsPsych 8 integration: the `webeyetrack` extension and three plugins (camera with the
// face-position guide, calibration, validation with a recalibration loop), written against
// jsPsych's extension / plugin interface (jspsych/dist/index.d.ts: JsPsychExtension, JsPsychPlugin).
// Built as a classic script (web/dist/jspsych-webeyetrack.js) defining the globals
// jsPsychExtensionWebEyeTrack, jsPsychWebEyeTrackInitCamera, jsPsychWebEyeTrackCalibrate and
// jsPsychWebEyeTrackValidate, as jsPsych's own browser builds do.
//
//   initJsPsych({ extensions: [{ type: jsPsychExtensionWebEyeTrack, params: { options: {screen: {widthCm: 34, heightCm: 19}} } }] })
//   timeline: {type: jsPsychWebEyeTrackInitCamera}, {type: jsPsychWebEyeTrackCalibrate, points: 9},
//             {type: jsPsychWebEyeTrackValidate, threshold_deg: 3}, then any trial with
//             extensions: [{type: jsPsychExtensionWebEyeTrack, params: {targets: ['#text']}}]
//
// Trial data added by the extension (all times ms from the trial's on_load, all positions CSS px of
// the viewport, as clientX / clientY and getBoundingClientRect):
//   webeyetrack_samples    [{t, x, y, state, fixation}]  every tracked frame; x, y null unless state 'ok'
//                          (states: ok, blink, noFace, uncalibrated)
//   webeyetrack_fixations  [{id, t, duration, x, y, ongoing?}]  I-VT fixations that ended during the trial, and
//                          the one still going on at its end (ongoing: true, duration so far; x, y: its
//                          centroid when it was confirmed); t may be < 0 for one that began before the trial
//   webeyetrack_targets    {selector: {x, y, width, height, top, right, bottom, left}}  the elements named in
//                          the trial's `targets` param (when each first appears with a size; looked at
//                          on every change of the display element, at on_load and at the trial's end)
//   webeyetrack_viewport   {width, height, fills_screen}
//
// Positions: the tracker measures gaze on the physical screen (normalised to its width and height)
// and the extension maps it onto the viewport as if the viewport were the whole screen, which holds
// when the experiment runs fullscreen (jsPsych's plugin-fullscreen before the camera trial; the
// calibration dots are drawn in the same viewport, so personalisation absorbs small offsets).
// `fills_screen` says whether the viewport was the screen's size during the trial; analyses should
// treat trials without it with care (a windowed browser shifts and scales every position).
//
// Upload (optional): with `upload: {linkToken}` (or a participant link's #token in the page URL and
// `upload: true`), the extension starts a study-server session (/api/participant/sessions) and sends
// every sample, fixation and trial onset / offset marker in batches (/session/batches), the
// calibration and the validation's raw samples, and finishes the session on `finish()`; the session
// then appears in the researcher's dashboard like one from the study's own participant page.

import { runDots } from '../tracker/calibration_flow.js';
import { targetGrid } from '../tracker/metrics.js';
import { WebEyeTrack } from '../tracker/web_eye_track.js';
import { adviceFor, FacePreview, pagePoint } from './page.js';

export const VERSION = '0.1.0';

/** Whether the viewport is the whole screen (fullscreen, or a window the screen's size), 2 px slack. */
function fillsScreen() {
  if (globalThis.document?.fullscreenElement) return true;
  const sc = globalThis.screen;
  return Boolean(sc && Math.abs(innerWidth - sc.width) <= 2 && Math.abs(innerHeight - sc.height) <= 2);
}

/** jsPsych's ParameterType values (jspsych/dist/index.d.ts); not imported, so that the page's jsPsych is the only copy. */
const P = { BOOL: 0, STRING: 1, INT: 2, FLOAT: 3, FUNCTION: 4, SELECT: 7, HTML_STRING: 8, OBJECT: 12, COMPLEX: 13 };

const round1 = (v) => (v === null || v === undefined ? null : Math.round(v * 10) / 10);
const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));

/** Study-server uploads of one session (the participant API in server/routers/participant.py). */
class StudyUpload {
  /** @param {{apiBase?: string, linkToken: string}} cfg */
  constructor({ apiBase = '', linkToken }) {
    this.api = `${apiBase.replace(/\/$/, '')}/api/participant`;
    this.linkToken = linkToken;
    this.token = null;
    this.seq = 0;
    this.t0 = null; // sample clock at the session's start
    this.samples = [];
    this.fixations = [];
    this.markers = [];
    this.errors = [];
    this.sent = { batches: 0, samples: 0, markers: 0, fixations: 0 };
    this.queue = Promise.resolve();
  }

  async post(path, body, auth = true) {
    const headers = { 'Content-Type': 'application/json' };
    if (auth) headers.Authorization = `Bearer ${this.token}`;
    const r = await fetch(`${this.api}${path}`, { method: 'POST', headers, body: JSON.stringify(body) });
    if (!r.ok) throw new Error(`POST ${path}: HTTP ${r.status} ${(await r.text()).slice(0, 300)}`);
    return r.status === 204 ? null : r.json();
  }

  /** @param {WebEyeTrack} tracker */
  async open(tracker) {
    const s = tracker.options.screen;
    const video = tracker.video;
    const track = video?.srcObject?.getVideoTracks?.()[0];
    const created = await this.post('/sessions', {
      link_token: this.linkToken, consent: true, gaze_source: `webeyetrack-jspsych ${VERSION}`,
      device: {
        user_agent: navigator.userAgent.slice(0, 500), language: (navigator.language || '').slice(0, 50),
        hardware_concurrency: navigator.hardwareConcurrency ?? null, device_pixel_ratio: globalThis.devicePixelRatio || null,
        camera_label: (track?.label || '').slice(0, 200), camera_width_px: video?.videoWidth || null, camera_height_px: video?.videoHeight || null,
        cross_origin_isolated: Boolean(globalThis.crossOriginIsolated),
      },
      screen: { width_px: innerWidth, height_px: innerHeight, width_cm: s.widthCm * (innerWidth / s.widthPx), height_cm: s.heightCm * (innerHeight / s.heightPx) },
      url_params: Object.fromEntries(new URLSearchParams(location.search)),
    }, false);
    this.token = created.session_token;
    this.created = created;
    return created;
  }

  t(sampleT) {
    this.t0 ??= sampleT;
    return Math.max(0, sampleT - this.t0);
  }

  /** @param {import('../tracker/sample.js').GazeSample} s */
  addSample(s) {
    if (!this.token) return;
    const hp = s.headPose;
    const ok = s.state === 'ok' && s.x !== null;
    this.samples.push({
      t_ms: this.t(s.t), x: ok ? clamp(s.x, -2, 2) : null, y: ok ? clamp(s.y, -2, 2) : null, state: s.state,
      fixation_id: s.fixationId ?? null, confidence: s.confidence ?? null,
      distance_cm: s.faceDistanceCm > 0 && s.faceDistanceCm <= 300 ? s.faceDistanceCm : null,
      head_yaw_deg: hp ? hp.yawDeg : null, head_pitch_deg: hp ? hp.pitchDeg : null, head_roll_deg: hp ? hp.rollDeg : null,
      head_x_cm: hp ? clamp(hp.faceOriginCm[0], -1000, 1000) : null, head_y_cm: hp ? clamp(hp.faceOriginCm[1], -1000, 1000) : null,
      head_z_cm: hp ? clamp(hp.faceOriginCm[2], -1000, 1000) : null,
    });
  }

  /** @param {import('../tracker/fixation.js').FixationEvent} e */
  addFixation(e) {
    if (!this.token || e.type !== 'end') return;
    this.fixations.push({ fixation_id: e.id, onset_ms: this.t(e.startMs), duration_ms: e.durationMs, x: clamp(e.x, -2, 2), y: clamp(e.y, -2, 2), n_samples: e.samples });
  }

  marker(kind, sampleT, label = '') {
    if (this.token) this.markers.push({ t_ms: this.t(sampleT), kind, label: String(label).slice(0, 200) });
  }

  /** Send what is buffered (in order, one batch after the other; at most the server's batch sizes). */
  flush() {
    if (!this.token) return this.queue;
    while (this.samples.length || this.markers.length || this.fixations.length) {
      const batch = { seq: this.seq++, samples: this.samples.splice(0, 1000), markers: this.markers.splice(0, 200), fixations: this.fixations.splice(0, 200) };
      this.send(() => this.post('/session/batches', batch).then(() => {
        this.sent.batches += 1;
        this.sent.samples += batch.samples.length;
        this.sent.markers += batch.markers.length;
        this.sent.fixations += batch.fixations.length;
      }));
    }
    return this.queue;
  }

  /** Queue one request after the others; a failure is recorded (the experiment goes on). */
  send(fn) {
    if (!this.token) return this.queue;
    this.queue = this.queue.then(fn).catch((err) => {
      this.errors.push(String(err?.message ?? err));
      console.warn('webeyetrack upload:', err);
    });
    return this.queue;
  }
}

/** The `webeyetrack` jsPsych extension. */
export class WebEyeTrackExtension {
  /** @type {string | null} where the asset kit is when `assetBase` is not given (the classic script's folder) */
  static scriptBase = null;

  static info = {
    name: 'webeyetrack',
    version: VERSION,
    data: {
      webeyetrack_samples: { type: P.COMPLEX, array: true, nested: { t: { type: P.INT }, x: { type: P.FLOAT }, y: { type: P.FLOAT }, state: { type: P.STRING }, fixation: { type: P.INT } } },
      webeyetrack_fixations: { type: P.COMPLEX, array: true, nested: { id: { type: P.INT }, t: { type: P.INT }, duration: { type: P.INT }, x: { type: P.FLOAT }, y: { type: P.FLOAT } } },
      webeyetrack_targets: { type: P.OBJECT },
      webeyetrack_viewport: { type: P.OBJECT },
    },
  };

  /** @param {any} jsPsych */
  constructor(jsPsych) {
    this.jsPsych = jsPsych;
    /** @type {WebEyeTrack | null} */
    this.tracker = null;
    this.config = { options: {}, assetBase: null, upload: null };
    this.upload = null;
    this.trial = null;
    this.offset = null; // performance.now() - sample clock, from the last frame
    this.calibrated = false;
    this.lastValidation = null;
    /** @type {import('../tracker/fixation.js').FixationEvent | null} the confirmed fixation going on now */
    this.openFixation = null;
  }

  /**
   * @param {{options?: object, assetBase?: string, upload?: boolean | {linkToken?: string, apiBase?: string}}} [params]
   *   options: WebEyeTrack.create() options (screen size in cm, ...); assetBase: where the asset kit is
   *   [this script's folder]; upload: send the data to a study-server session (true: the link token
   *   from the page URL's #fragment)
   */
  async initialize(params = {}) {
    this.config = { options: params.options ?? {}, assetBase: params.assetBase ?? WebEyeTrackExtension.scriptBase ?? null, upload: params.upload ?? null };
  }

  /** Create the tracker and open the camera (the init-camera plugin calls it); idempotent. */
  async start() {
    if (this.tracker) return this.tracker;
    this._starting ??= (async () => {
      const opts = { ...this.config.options, features: true };
      if (this.config.assetBase && opts.assetBase === undefined) opts.assetBase = this.config.assetBase;
      const tracker = await WebEyeTrack.create(opts);
      try {
        await tracker.start();
      } catch (err) {
        await tracker.dispose();
        throw err;
      }
      tracker.onResult((r, timings) => this._onResult(r, timings));
      this.tracker = tracker;
      const up = this.config.upload;
      if (up) {
        const linkToken = (typeof up === 'object' && up.linkToken) || location.hash.slice(1);
        if (linkToken) {
          this.upload = new StudyUpload({ apiBase: (typeof up === 'object' && up.apiBase) || '', linkToken });
          await this.upload.open(tracker).catch((err) => {
            this.upload.errors.push(String(err?.message ?? err));
            console.warn('webeyetrack upload: no session', err);
          });
        }
      }
      return tracker;
    })().finally(() => { this._starting = null; });
    return this._starting;
  }

  /** @param {import('../tracker/result.js').TrackerResult} r @param {any} timings */
  _onResult(r, timings) {
    const s = r.sample;
    // The frame's capture time on the page's clock: now minus its capture-to-sample time.
    const captured = performance.now() - (Number.isFinite(timings?.total) ? timings.total : 0);
    this.offset = captured - s.t;
    this.upload?.addSample(s);
    for (const e of r.events) {
      this.upload?.addFixation(e);
      if (e.type === 'start') this.openFixation = e;
      else if (this.openFixation?.id === e.id) this.openFixation = null;
    }
    const tr = this.trial;
    if (!tr || tr.onset === null) return;
    const t = captured - tr.onset;
    if (t >= 0) {
      const p = pagePoint(s);
      tr.samples.push({ t: Math.round(t), x: p ? round1(p.x) : null, y: p ? round1(p.y) : null, state: s.state, fixation: s.fixationId ?? null });
      if (this.openFixation && s.fixationId === this.openFixation.id) tr.openUntil = s.t;
    }
    for (const e of r.events) {
      if (e.type !== 'end') continue;
      const start = e.startMs + this.offset - tr.onset;
      if (start + e.durationMs < 0) continue;
      tr.fixations.push({ id: e.id, t: Math.round(start), duration: Math.round(e.durationMs), x: round1((e.x + 0.5) * innerWidth), y: round1((e.y + 0.5) * innerHeight) });
    }
  }

  _measureTargets() {
    const tr = this.trial;
    if (!tr) return;
    const root = this.jsPsych.getDisplayElement();
    for (const sel of tr.selectors) {
      const had = tr.targets[sel];
      if (had && had.width > 0 && had.height > 0) continue; // the first laid-out box (an image has none before it loads)
      const el = root.querySelector(sel);
      if (!el) continue;
      const b = el.getBoundingClientRect();
      tr.targets[sel] = { x: b.x, y: b.y, width: b.width, height: b.height, top: b.top, right: b.right, bottom: b.bottom, left: b.left };
    }
  }

  /** @param {{targets?: string[]}} [params] */
  on_start(params = {}) {
    this.trial = { selectors: params.targets ?? [], targets: {}, samples: [], fixations: [], onset: null, observer: null, openUntil: undefined };
    const root = this.jsPsych.getDisplayElement();
    const measure = () => this._measureTargets();
    // Elements appear (childList), get their size (a canvas's width / height attributes) or load (an img).
    this.trial.observer = new MutationObserver(measure);
    this.trial.observer.observe(root, { childList: true, subtree: true, attributes: true, attributeFilter: ['width', 'height', 'style', 'class', 'src'] });
    root.addEventListener('load', measure, true);
    this.trial.unlisten = () => root.removeEventListener('load', measure, true);
  }

  on_load() {
    if (!this.trial) return;
    this.trial.onset = performance.now();
    this._measureTargets();
    const label = this._trialLabel();
    if (this.tracker?.lastSample) this.upload?.marker('stimulus_onset', this.tracker.lastSample.t, label);
  }

  _trialLabel() {
    try {
      const trial = this.jsPsych.getCurrentTrial();
      return `trial ${this.jsPsych.getProgress().current_trial_global} ${trial?.type?.info?.name ?? ''}`.trim();
    } catch {
      return '';
    }
  }

  on_finish() {
    const tr = this.trial;
    if (!tr) return {};
    this._measureTargets();
    this.trial = null;
    tr.observer?.disconnect();
    tr.unlisten?.();
    const e = this.openFixation;
    if (e && tr.openUntil !== undefined && this.offset !== null) {
      // The fixation still going on at the trial's end (it may have begun before the trial): its
      // duration so far, flagged `ongoing`.
      tr.fixations.push({
        id: e.id, t: Math.round(e.startMs + this.offset - tr.onset), duration: Math.round(tr.openUntil - e.startMs),
        x: round1((e.x + 0.5) * innerWidth), y: round1((e.y + 0.5) * innerHeight), ongoing: true,
      });
    }
    if (this.tracker?.lastSample) this.upload?.marker('stimulus_offset', this.tracker.lastSample.t, this._trialLabel());
    this.upload?.flush();
    return {
      webeyetrack_samples: tr.samples,
      webeyetrack_fixations: tr.fixations,
      webeyetrack_targets: tr.targets,
      webeyetrack_viewport: { width: innerWidth, height: innerHeight, fills_screen: fillsScreen() },
    };
  }

  /**
   * End of the experiment: send what is left, finish the study-server session, stop the camera.
   * @param {'completed' | 'aborted'} [status='completed']
   * @returns {Promise<{session: boolean, sent: object, errors: string[]} | null>}  the upload's summary
   */
  async finish(status = 'completed') {
    const up = this.upload;
    if (up?.token) {
      up.flush();
      up.send(() => up.post('/session/finish', { status }));
      await up.queue;
    }
    const t = this.tracker;
    this.tracker = null;
    if (t) await t.dispose();
    return up ? { session: Boolean(up.token), sent: { ...up.sent }, errors: [...up.errors], completionUrl: up.created?.completion_url ?? null } : null;
  }
}

/** The extension instance of this jsPsych (the plugins' way to the tracker). */
function extensionOf(jsPsych) {
  const ext = jsPsych.extensions?.webeyetrack;
  if (!ext) throw new Error('add the webeyetrack extension to initJsPsych({extensions: [{type: jsPsychExtensionWebEyeTrack}]})');
  return ext;
}

/** Camera permission, then the face-position guide; Continue is enabled once the position is good. */
export class WebEyeTrackInitCameraPlugin {
  static info = {
    name: 'webeyetrack-init-camera',
    version: VERSION,
    parameters: {
      instructions: { type: P.HTML_STRING, default: '<p>Position your face in the camera image: at arm\'s length, centred, in good light. Continue becomes available when your position is good.</p>' },
      button_label: { type: P.STRING, default: 'Continue' },
      /** Continue only once the guide says 'good' (false: as soon as a face is measured) */
      require_good_position: { type: P.BOOL, default: true },
      preview_width: { type: P.INT, default: 480 },
    },
    data: {
      load_time: { type: P.INT }, camera: { type: P.STRING }, landmarks: { type: P.STRING }, model: { type: P.STRING },
      distance_cm: { type: P.FLOAT }, advice: { type: P.STRING }, error: { type: P.STRING },
    },
  };

  constructor(jsPsych) {
    this.jsPsych = jsPsych;
  }

  async trial(display, trial) {
    const ext = extensionOf(this.jsPsych);
    const t0 = performance.now();
    display.innerHTML = '<p class="wet-camera-status">Starting the camera and the eye tracker...</p>';
    let tracker;
    try {
      tracker = await ext.start();
    } catch (err) {
      const msg = String(err?.message ?? err);
      display.innerHTML = `<p>The experiment cannot continue: the camera or the eye tracker did not start.</p><p>${/NotAllowed|Permission/i.test(msg) ? 'Camera permission was denied.' : msg.replace(/</g, '&lt;')}</p>`;
      return new Promise(() => {}); // stays on this message, as jsPsych's own init-camera does
    }
    const loadTime = Math.round(performance.now() - t0);
    display.innerHTML = `<div class="wet-init-camera"><div class="wet-preview"></div>${trial.instructions}<button class="jspsych-btn" id="webeyetrack-init-continue" disabled>${trial.button_label}</button></div>`;
    const button = display.querySelector('#webeyetrack-init-continue');
    const preview = new FacePreview(tracker, { container: display.querySelector('.wet-preview'), fixed: false, width: trial.preview_width, ids: { box: 'webeyetrack-face-box', message: 'webeyetrack-face-message' } });
    preview.message.style.position = 'static';
    preview.root.style.marginBottom = '3em';
    let last = null;
    const off = tracker.onResult((r) => {
      last = adviceFor(r, tracker.video?.videoWidth ?? 0, tracker.video?.videoHeight ?? 0);
      const ready = trial.require_good_position ? last.code === 'good' : Boolean(r.sample.headPose);
      button.disabled = !ready;
    });
    await new Promise((resolve) => button.addEventListener('click', resolve, { once: true }));
    off();
    preview.remove();
    display.innerHTML = '';
    const lastSample = tracker.lastSample;
    this.jsPsych.finishTrial({
      load_time: loadTime, camera: `${tracker.video?.videoWidth}x${tracker.video?.videoHeight}`,
      landmarks: `${tracker.info.landmarks.where}:${tracker.info.landmarks.backend}`, model: tracker.info.model?.name ?? null,
      distance_cm: lastSample?.faceDistanceCm ? round1(lastSample.faceDistanceCm) : null, advice: last?.code ?? null,
    });
  }
}

/** On-device calibration on N dots; the personalised head is saved (and reused with use_saved). */
export class WebEyeTrackCalibratePlugin {
  static info = {
    name: 'webeyetrack-calibrate',
    version: VERSION,
    parameters: {
      points: { type: P.SELECT, options: [5, 9], default: 9 },
      dot_ms: { type: P.INT, default: 1800 },
      settle_ms: { type: P.INT, default: 600 },
      margin: { type: P.FLOAT, default: 0.1 },
      /** save the personalised head in IndexedDB (saveCalibration) */
      save: { type: P.BOOL, default: true },
      /** skip the dots when a saved calibration of this user, camera and model loads (loadCalibration) */
      use_saved: { type: P.BOOL, default: false },
      instructions: { type: P.HTML_STRING, default: '<p>Look at each dot until it moves. Keep your head still.</p>' },
      instructions_ms: { type: P.INT, default: 1500 },
    },
    data: {
      points: { type: P.COMPLEX, array: true }, samples: { type: P.INT }, source: { type: P.STRING }, saved: { type: P.BOOL },
      duration_ms: { type: P.INT }, error: { type: P.STRING },
    },
  };

  constructor(jsPsych) {
    this.jsPsych = jsPsych;
  }

  async trial(display, trial) {
    const ext = extensionOf(this.jsPsych);
    const tracker = await ext.start();
    const t0 = performance.now();
    if (trial.use_saved && (await tracker.loadCalibration().catch(() => false))) {
      ext.calibrated = true;
      this.jsPsych.finishTrial({ points: [], samples: 0, source: 'saved', saved: true, duration_ms: Math.round(performance.now() - t0) });
      return;
    }
    display.innerHTML = trial.instructions;
    await new Promise((r) => setTimeout(r, trial.instructions_ms));
    display.innerHTML = '';
    const data = await calibrate(ext, trial);
    this.jsPsych.finishTrial({ ...data, duration_ms: Math.round(performance.now() - t0) });
  }
}

/** Calibrate with the built-in dots (and upload the result); shared by the calibrate and validate plugins. */
async function calibrate(ext, { points, dot_ms, settle_ms, margin, save }) {
  const tracker = ext.tracker;
  const t0 = performance.now();
  if (tracker.lastSample) ext.upload?.marker('calibration_start', tracker.lastSample.t);
  let r, error = null;
  try {
    r = await tracker.calibrate({ points, dotMs: dot_ms, settleMs: settle_ms, margin });
  } catch (err) {
    error = String(err?.message ?? err);
  }
  if (tracker.lastSample) ext.upload?.marker('calibration_end', tracker.lastSample.t);
  if (error) return { points: [], samples: 0, source: 'dots', saved: false, error };
  ext.calibrated = true;
  let saved = false;
  if (save) saved = Boolean(await tracker.saveCalibration().catch(() => null));
  const pts = r.points.map((p) => ({ x: round1((p.target[0] + 0.5) * innerWidth), y: round1((p.target[1] + 0.5) * innerHeight), samples: p.samples }));
  ext.upload?.send(() => ext.upload.post('/session/calibration', {
    points: r.points.map((p) => ({ target_x: p.target[0], target_y: p.target[1], n_samples: p.samples })), duration_ms: performance.now() - t0,
  }));
  return { points: pts, samples: r.points.reduce((a, p) => a + p.samples, 0), source: 'dots', saved };
}

/** Validation dots: accuracy and precision (deg, cm, px); under the threshold, recalibrate and validate again. */
export class WebEyeTrackValidatePlugin {
  static info = {
    name: 'webeyetrack-validate',
    version: VERSION,
    parameters: {
      points: { type: P.SELECT, options: [5, 9], default: 5 },
      dot_ms: { type: P.INT, default: 1500 },
      settle_ms: { type: P.INT, default: 600 },
      margin: { type: P.FLOAT, default: 0.15 },
      /** accuracy (mean offset, deg) above which the participant recalibrates; null: never */
      threshold_deg: { type: P.FLOAT, default: 3 },
      max_recalibrations: { type: P.INT, default: 2 },
      /** the recalibration's dots (as the calibrate plugin's parameters) */
      calibration_points: { type: P.SELECT, options: [5, 9], default: 9 },
      calibration_dot_ms: { type: P.INT, default: 1800 },
      show_result: { type: P.BOOL, default: false },
      recalibrate_message: { type: P.HTML_STRING, default: '<p>The eye tracker needs another calibration. Look at each dot until it moves.</p>' },
    },
    data: {
      accuracy_deg: { type: P.FLOAT }, accuracy_cm: { type: P.FLOAT }, accuracy_px: { type: P.FLOAT },
      precision_deg: { type: P.FLOAT }, precision_cm: { type: P.FLOAT }, precision_sd_deg: { type: P.FLOAT },
      data_loss_pct: { type: P.FLOAT }, passed: { type: P.BOOL }, attempts: { type: P.INT }, recalibrations: { type: P.INT },
      threshold_deg: { type: P.FLOAT }, per_point: { type: P.COMPLEX, array: true }, history: { type: P.COMPLEX, array: true },
    },
  };

  constructor(jsPsych) {
    this.jsPsych = jsPsych;
  }

  async trial(display, trial) {
    const ext = extensionOf(this.jsPsych);
    const tracker = await ext.start();
    const history = [];
    let report, passed, recalibrations = 0;
    for (;;) {
      report = await validateOnce(ext, trial);
      const acc = report.overall.accuracy.deg;
      passed = trial.threshold_deg === null || (acc !== null && acc <= trial.threshold_deg);
      history.push({ accuracy_deg: round2(acc), precision_deg: round2(report.overall.precision.deg), data_loss_pct: round2(report.overall.dataLossPct) });
      if (passed || recalibrations >= trial.max_recalibrations || !tracker.info.model) break;
      recalibrations += 1;
      display.innerHTML = trial.recalibrate_message;
      await new Promise((r) => setTimeout(r, 1500));
      display.innerHTML = '';
      await calibrate(ext, { points: trial.calibration_points, dot_ms: trial.calibration_dot_ms, settle_ms: trial.settle_ms, margin: 0.1, save: true });
    }
    const o = report.overall;
    const data = {
      accuracy_deg: round2(o.accuracy.deg), accuracy_cm: round2(o.accuracy.cm), accuracy_px: round2(o.accuracy.px),
      precision_deg: round2(o.precision.deg), precision_cm: round2(o.precision.cm), precision_sd_deg: round2(o.precisionSd.deg),
      data_loss_pct: round2(o.dataLossPct), passed, attempts: history.length, recalibrations, threshold_deg: trial.threshold_deg,
      per_point: report.points.map((p) => ({
        x: round1((p.target[0] + 0.5) * innerWidth), y: round1((p.target[1] + 0.5) * innerHeight),
        accuracy_deg: round2(p.accuracy.deg), precision_deg: round2(p.precision.deg), data_loss_pct: round2(p.dataLossPct),
      })),
      history,
    };
    ext.lastValidation = data;
    if (trial.show_result) {
      display.innerHTML = `<p>Accuracy ${data.accuracy_deg ?? '-'}&deg; (${data.accuracy_cm ?? '-'} cm), precision ${data.precision_deg ?? '-'}&deg;, data loss ${data.data_loss_pct}%.</p><button class="jspsych-btn" id="webeyetrack-validate-continue">Continue</button>`;
      await new Promise((resolve) => display.querySelector('#webeyetrack-validate-continue').addEventListener('click', resolve, { once: true }));
    }
    display.innerHTML = '';
    this.jsPsych.finishTrial(data);
  }
}

const round2 = (v) => (v === null || v === undefined || !Number.isFinite(v) ? null : Math.round(v * 100) / 100);

/** One validation pass: dots, the tracker's report, and the raw samples to the study server. */
async function validateOnce(ext, { points, dot_ms, settle_ms, margin }) {
  const tracker = ext.tracker;
  if (tracker.lastSample) ext.upload?.marker('validation_start', tracker.lastSample.t);
  const windows = await runDots(tracker, targetGrid(points, margin), { dotMs: dot_ms, settleMs: settle_ms });
  if (tracker.lastSample) ext.upload?.marker('validation_end', tracker.lastSample.t);
  const report = tracker.validationReport(windows);
  const up = ext.upload;
  if (up?.token) {
    const raw = windows.map((w) => ({
      target_x: w.target[0], target_y: w.target[1],
      samples: tracker.history.between(w.fromMs, w.toMs).slice(0, 600).map((s) => ({
        t_ms: up.t(s.t), x: s.state === 'ok' && s.x !== null ? clamp(s.x, -2, 2) : null, y: s.state === 'ok' && s.y !== null ? clamp(s.y, -2, 2) : null,
        state: s.state, distance_cm: s.faceDistanceCm > 0 && s.faceDistanceCm <= 300 ? s.faceDistanceCm : null,
      })),
    }));
    up.send(() => up.post('/session/validation', { points: raw }).then((summary) => { up.validationSummary = summary; }));
  }
  return report;
}
