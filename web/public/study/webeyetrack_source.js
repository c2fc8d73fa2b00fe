// GazeSource adapter over the WebEyeTrack tracker library (web/dist/webeyetrack.js, served at
// /static/webeyetrack.js): maps the tracker's samples and calibration onto the study page's
// gaze-source contract (see gaze_source.js): the tracker's sample states as they are, head pose,
// face distance and fixations.
//
// Clocks: the tracker stamps samples with the video's media time; the study page works in
// performance.now() ms. The offset between the two is estimated as the smallest
// (performance.now() - sample.t) seen so far, i.e. the sample that reached us with the least
// processing delay; calibration windows are converted back into the tracker's clock.

import { VERSION, WebEyeTrack } from '/static/webeyetrack.js';

import { collectValidation } from './gaze_source.js';


const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/**
 * @param {object} [o]
 * @param {MediaStream} [o.stream] camera stream opened by the page (never uploaded)
 * @param {string} [o.modelUrl] BlazeGaze export directory (default the tracker's, /models/blazegaze/)
 * @param {object} [o.tracker] extra WebEyeTrack options (``screen`` is merged into the window's size,
 *   e.g. {screen: {widthCm, heightCm}} from the participant page's card match)
 */
export async function createGazeSource({ stream = null, modelUrl = undefined, tracker: extra = {} } = {}) {
  const { screen = {}, ...rest } = extra;
  const tracker = await WebEyeTrack.create({
    ...rest,
    ...(modelUrl ? { modelUrl } : {}),
    // the stimulus window, with its physical size when the page measured it (else the tracker's default)
    screen: { widthPx: globalThis.innerWidth, heightPx: globalThis.innerHeight, ...screen },
  });
  let offset = Infinity; // performance.now() - tracker time, ms
  const distances = [];
  const model = tracker.info.model;
  const source = {
    name: `webeyetrack ${VERSION}${model ? ` ${model.name}` : ''}${model?.testFixture && !/fixture/i.test(model.name) ? ' (TEST FIXTURE model)' : ''}`.slice(0, 100),
    tracker,
    onGaze(cb) {
      return tracker.onGaze((s) => {
        offset = Math.min(offset, performance.now() - s.t);
        if (Number.isFinite(s.faceDistanceCm)) {
          distances.push(s.faceDistanceCm);
          if (distances.length > 300) distances.shift();
        }
        const h = s.headPose;
        cb({
          t_ms: s.t + offset, x: s.x, y: s.y, state: s.state, fixation_id: s.fixationId,
          confidence: s.confidence, distance_cm: s.faceDistanceCm,
          head_yaw_deg: h?.yawDeg ?? null, head_pitch_deg: h?.pitchDeg ?? null, head_roll_deg: h?.rollDeg ?? null,
          head_x_cm: h?.faceOriginCm?.[0] ?? null, head_y_cm: h?.faceOriginCm?.[1] ?? null, head_z_cm: h?.faceOriginCm?.[2] ?? null,
        });
      });
    },
    /** Fixations as they end (the tracker's I-VT 'end' events), on the page's clock. */
    onFixation(cb) {
      return tracker.onFixation((e) => {
        if (e.type !== 'end' || !Number.isFinite(offset)) return;
        cb({ fixation_id: e.id, onset_ms: e.startMs + offset, duration_ms: e.durationMs, x: e.x, y: e.y, n_samples: e.samples });
      });
    },
    async start(opts = {}) { await tracker.start(opts.stream ?? stream ?? undefined); },
    async stop() { await tracker.stop(); },
    /** Calibration on the page's own targets: each settled window is handed to the tracker. */
    async calibrate(targets, ui, { settleMs = 500 } = {}) {
      await tracker.resetCalibration();
      const points = [];
      for (const t of targets) {
        await ui.show(t);
        await sleep(settleMs);
        const fromMs = performance.now() - offset;
        await sleep(ui.pointMs);
        const toMs = performance.now() - offset;
        let r = { samples: 0 };
        if (model && Number.isFinite(offset)) r = await tracker.addCalibrationPoint([t.x, t.y], { fromMs, toMs });
        points.push({ target_x: t.x, target_y: t.y, n_samples: r.samples ?? 0 });
      }
      ui.hide();
      return { points };
    },
    async validate(targets, ui) {
      const result = await collectValidation(source, targets, ui);
      const sorted = [...distances].sort((a, b) => a - b);
      const d = sorted.length ? sorted[Math.floor(sorted.length / 2)] : null;
      if (d !== null && d > 10 && d <= 300) result.viewing_distance_cm = d;
      return result;
    },
  };
  return source;
}
