// The gaze-source interface of the participant page, a loader, and a pointer source for pilots.
//
// The participant page never talks to a camera model itself: it drives a GazeSource. The
// WebEyeTrack tracker library provides one through the adapter at TRACKER_MODULE_URL (exporting
// `createGazeSource(options)`); `?source=pointer` pilots the whole study flow with the mouse as
// "gaze" (recorded as gaze_source "pointer-pilot", never real eye data).
//
// Contract (all coordinates normalised: screen centre (0, 0), +x right, +y down, on-screen range
// [-0.5, 0.5]; times are performance.now() timestamps in ms):
//
//   interface GazeSource {
//     name: string;                                   // e.g. "webeyetrack 0.1.0"
//     onGaze(cb: (s: GazeSample) => void): () => void // subscribe; returns unsubscribe
//     onFixation?(cb: (f: Fixation) => void): () => void // optional: fixations as they end
//     start(opts?: {stream?: MediaStream, video?: HTMLVideoElement}): Promise<void>
//     stop(): Promise<void>
//     calibrate?(targets: Target[], ui: TargetUI): Promise<{points: CalibrationPoint[]}>   // optional
//     validate(targets: Target[], ui: TargetUI): Promise<ValidationQuality>
//   }
//   GazeSample = {t_ms, x|null, y|null, state: 'ok'|'blink'|'noFace'|'uncalibrated' (the tracker's states),
//                 fixation_id?, confidence?, distance_cm?, head_yaw_deg?, head_pitch_deg?, head_roll_deg?,
//                 head_x_cm?, head_y_cm?, head_z_cm?}
//   Fixation = {fixation_id, onset_ms, duration_ms, x, y, n_samples}
//   Target = {x, y}
//   TargetUI = {show(target): Promise<void>  // resolves once the target is on screen
//               hide(): void, pointMs: number}
//   ValidationQuality = {points: [{target_x, target_y, samples: [{t_ms, x, y, state, distance_cm?}]}], viewing_distance_cm?}
//     -- every sample per validation target (not-ok ones count as data loss); the SERVER computes
//        accuracy/precision from it with the tracker's own metric.
//
// Only numbers leave the source: the camera stream stays in the page.

/** The sample states (the tracker's GazeSample.state, stored and exported under these names). */
export const SAMPLE_STATES = Object.freeze(['ok', 'blink', 'noFace', 'uncalibrated']);

/**
 * A source's sample state as uploaded: one of SAMPLE_STATES; 'ok' only with a finite point.
 * @param {{state?: string, x?: number|null, y?: number|null}} s
 */
export function sampleState(s) {
  if (s.state === 'ok' || s.state === undefined) return Number.isFinite(s.x) && Number.isFinite(s.y) ? 'ok' : 'noFace';
  return SAMPLE_STATES.includes(s.state) ? s.state : 'noFace';
}

/** The adapter over the tracker library (web/public/study/webeyetrack_source.js). */
export const TRACKER_MODULE_URL = '/static/study/webeyetrack_source.js';

/** Calibration/validation target layouts (normalised), margins 10% of the screen. */
export function targetGrid(n) {
  const e = 0.4;
  const grids = {
    4: [[-e, -e], [e, -e], [-e, e], [e, e]],
    5: [[0, 0], [-e, -e], [e, -e], [-e, e], [e, e]],
    9: [-e, 0, e].flatMap((y) => [-e, 0, e].map((x) => [x, y])),
    13: [...[-e, 0, e].flatMap((y) => [-e, 0, e].map((x) => [x, y])),
      [-e / 2, -e / 2], [e / 2, -e / 2], [-e / 2, e / 2], [e / 2, e / 2]],
  };
  const g = grids[n];
  if (!g) throw new Error(`no target layout with ${n} points (4, 5, 9 or 13)`);
  return g.map(([x, y]) => ({ x, y }));
}

/**
 * Generic validation for any source: show each target, let the eyes settle, then keep the
 * source's samples for `ui.pointMs` (all of them: samples that are not 'ok' count as data loss).
 * @returns {Promise<{points: {target_x: number, target_y: number, samples: {t_ms: number, x: number|null, y: number|null, state: string, distance_cm?: number}[]}[]}>}
 */
export async function collectValidation(source, targets, ui, { settleMs = 500, sleep = defaultSleep } = {}) {
  const points = [];
  for (const target of targets) {
    await ui.show(target);
    await sleep(settleMs);
    const samples = [];
    const off = source.onGaze((s) => {
      if (samples.length >= 600) return;
      const state = sampleState(s);
      const ok = state === 'ok';
      const v = { t_ms: Math.max(0, s.t_ms), x: ok ? s.x : null, y: ok ? s.y : null, state };
      if (Number.isFinite(s.distance_cm) && s.distance_cm > 0 && s.distance_cm <= 300) v.distance_cm = s.distance_cm;
      samples.push(v);
    });
    await sleep(ui.pointMs);
    off();
    points.push({ target_x: target.x, target_y: target.y, samples });
  }
  ui.hide();
  return { points };
}

function defaultSleep(ms) { return new Promise((r) => setTimeout(r, ms)); }

/**
 * Mouse/touch position as "gaze", sampled at `rateHz`: pilots the study flow without a tracker.
 * Data recorded with it are labelled gaze_source "pointer-pilot".
 */
export class PointerGazeSource {
  constructor({ rateHz = 30, target = globalThis.window } = {}) {
    this.name = 'pointer-pilot';
    this.rateHz = rateHz;
    this.target = target;
    this.listeners = new Set();
    this.pos = null;
    this.timer = null;
    this.fixationId = 0;
    this._move = (e) => {
      const p = e.touches ? e.touches[0] : e;
      const nx = p.clientX / this.target.innerWidth - 0.5;
      const ny = p.clientY / this.target.innerHeight - 0.5;
      if (this.pos && Math.hypot(nx - this.pos.x, ny - this.pos.y) > 0.03) this.fixationId += 1;
      this.pos = { x: nx, y: ny };
    };
  }

  onGaze(cb) { this.listeners.add(cb); return () => this.listeners.delete(cb); }

  async start() {
    this.target.addEventListener('pointermove', this._move);
    this.target.addEventListener('touchmove', this._move);
    this.timer = setInterval(() => {
      const s = this.pos
        ? { t_ms: performance.now(), x: this.pos.x, y: this.pos.y, state: 'ok', fixation_id: this.fixationId, confidence: 1 }
        : { t_ms: performance.now(), x: null, y: null, state: 'noFace' };
      this.listeners.forEach((cb) => cb(s));
    }, 1000 / this.rateHz);
  }

  async stop() {
    clearInterval(this.timer);
    this.target.removeEventListener('pointermove', this._move);
    this.target.removeEventListener('touchmove', this._move);
  }

  async calibrate(targets, ui) {
    for (const t of targets) { await ui.show(t); await defaultSleep(ui.pointMs); }
    ui.hide();
    return { points: targets.map((t) => ({ target_x: t.x, target_y: t.y, n_samples: 0 })) };
  }

  async validate(targets, ui) { return collectValidation(this, targets, ui); }
}

/**
 * The gaze source for this page: `kind === 'pointer'` gives the pilot source, anything else
 * loads the tracker library from TRACKER_MODULE_URL.
 */
export async function loadGazeSource(kind, options = {}) {
  if (kind === 'pointer') return new PointerGazeSource(options);
  let mod;
  try {
    mod = await import(TRACKER_MODULE_URL);
  } catch (err) {
    throw new Error(`the eye tracker is not installed on this server (${TRACKER_MODULE_URL}: ${err.message})`, { cause: err });
  }
  if (typeof mod.createGazeSource !== 'function') {
    throw new Error(`${TRACKER_MODULE_URL} does not export createGazeSource()`);
  }
  const source = await mod.createGazeSource(options);
  for (const m of ['onGaze', 'start', 'stop', 'validate']) {
    if (typeof source[m] !== 'function') throw new Error(`gaze source lacks ${m}()`);
  }
  return source;
}
