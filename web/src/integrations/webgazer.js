// A WebGazer drop-in on top of WebEyeTrack: an object with WebGazer's API (the verbs its users and
// jsPsych's extension-webgazer / plugin-webgazer-* call), so that a WebGazer page runs by swapping
// one script (`webgazer.js` -> `/static/webgazer.js`, built from webgazer_global.js). Written from
// WebGazer's documented API only.
//
// What maps to what:
//   begin()                       WebEyeTrack.create() + start() (camera), restores a saved calibration
//   setGazeListener(fn)           fn({x, y}, elapsedMs) per tracked frame; x, y page px of the viewport
//                                 (clientX / clientY); null while the tracker has no 'ok' sample
//   getCurrentPrediction()        the latest 'ok' sample as {x, y, t (performance.now() ms), state}, else null
//   pause() / resume()            stop / restart the listener and the dot (frames are still tracked)
//   recordScreenPosition(x, y, 'click')   a calibration look: repeated calls at the same point (jsPsych's
//                                 'view' calibration calls it every frame) become one calibration point over
//                                 that window; a lone call is a click (the clickstream window before it).
//                                 'move' events are ignored (a pointer is no evidence of where one looks).
//                                 The head is then personalised on device, and saved when
//                                 saveDataAcrossSessions is on (WebGazer's default).
//   add/removeMouseEventListeners()  page clicks as recordScreenPosition(x, y, 'click'); on after begin(), as in WebGazer
//   clearData()                   forget (and delete) the calibration
//   setRegression / setTracker / applyKalmanFilter   accepted, no effect (one model; One Euro smoothing)
// Differences from WebGazer: no prediction before calibration (null instead of a guess); the mouse's
// movements never train the model.

import { WebEyeTrack } from '../tracker/web_eye_track.js';
import { FacePreview, GazeDot, pagePoint, pageToNorm } from './page.js';

/** Calls closer than this (ms, the sample clock) to the previous one at the same point join its window. */
const JOIN_GAP_MS = 300;
/** A window at least this long is a dwell (a calibration point over the window), else a click. */
const DWELL_MS = 200;

/**
 * A new WebGazer-compatible object.
 * @param {{assetBase?: string | null, options?: object}} [defaults]  what the WebEyeTrack options
 *   default to (the script's own folder for the asset kit); `params.webeyetrack` overrides per page
 */
export function createWebgazer({ assetBase = null, options = {} } = {}) {
  /** @type {WebEyeTrack | null} */
  let tracker = null;
  let starting = null;
  let listener = null;
  let beganAt = 0;
  let paused = false;
  let latest = null; // {x, y, t, state}
  let preview = null, dot = null;
  let mouseHandler = null;
  let pending = null; // {x, y, fromMs, toMs, calls}
  let flushTimer = null, adaptTimer = null;
  let work = Promise.resolve();
  const show = { video: true, faceOverlay: true, faceFeedbackBox: true, predictionPoints: true };
  const calibration = { points: 0, clicks: 0, personalised: 0, saved: 0, lastError: null };

  const params = {
    showVideo: true, showFaceOverlay: true, showFaceFeedbackBox: true, showGazeDot: true, showVideoPreview: true,
    saveDataAcrossSessions: true, applyKalmanFilter: true,
    videoElementId: 'webgazerVideoFeed', videoContainerId: 'webgazerVideoContainer', faceOverlayId: 'webgazerFaceOverlay',
    faceFeedBackBoxId: 'webgazerFaceFeedbackBox', gazeDotId: 'webgazerGazeDot',
    videoViewerWidth: 320, camConstraints: { video: { width: 640, height: 480, facingMode: 'user' } },
    /** WebEyeTrack.create() options for this page (screen size in cm, modelUrl, ...) */
    webeyetrack: {},
  };

  const now = () => tracker?.lastSample?.t ?? 0;
  const run = (fn) => {
    work = work.then(fn).catch((err) => {
      calibration.lastError = String(err?.message ?? err);
      console.warn('webgazer (WebEyeTrack):', err);
    });
    return work;
  };

  function onSample(s) {
    const p = pagePoint(s);
    latest = p ? { x: p.x, y: p.y, t: performance.now(), state: s.state } : null;
    if (paused) return;
    if (dot) dot.move(show.predictionPoints ? p : null);
    if (listener) {
      try {
        listener(latest ? { x: latest.x, y: latest.y } : null, performance.now() - beganAt);
      } catch (err) {
        console.error(err);
      }
    }
  }

  function applyVisibility() {
    preview?.show({ video: show.video, box: show.faceFeedbackBox, overlay: show.faceOverlay });
    if (dot) dot.enabled = show.predictionPoints;
    if (dot && !show.predictionPoints) dot.move(null);
  }

  async function start() {
    const camera = params.camConstraints?.video && typeof params.camConstraints.video === 'object' ? params.camConstraints.video : undefined;
    const opts = { ...options, ...params.webeyetrack, features: true };
    if (assetBase && opts.assetBase === undefined) opts.assetBase = assetBase;
    if (camera && opts.camera === undefined) opts.camera = camera;
    const t = await WebEyeTrack.create(opts);
    try {
      await t.start();
    } catch (err) {
      await t.dispose();
      throw err;
    }
    tracker = t;
    beganAt = performance.now();
    if (params.saveDataAcrossSessions) await t.loadCalibration().catch(() => false);
    t.onGaze(onSample);
    preview = new FacePreview(t, {
      ids: { root: params.videoContainerId, video: params.videoElementId, box: params.faceFeedBackBoxId, overlay: params.faceOverlayId },
      width: params.videoViewerWidth,
    });
    dot = new GazeDot(params.gazeDotId);
    applyVisibility();
    webgazer.addMouseEventListeners(); // as WebGazer: clicks calibrate from the start (jsPsych's extension turns it off)
  }

  function flush() {
    clearTimeout(flushTimer);
    flushTimer = null;
    const p = pending;
    pending = null;
    if (!p || !tracker) return;
    const t = tracker;
    run(async () => {
      if (p.toMs - p.fromMs >= DWELL_MS) {
        const r = await t.addCalibrationPoint(pageToNorm(p.x, p.y), { fromMs: p.fromMs, toMs: p.toMs, adapt: false });
        if (r.samples > 0) calibration.points += 1;
      } else {
        const r = await t.addClick(p.x, p.y);
        if (r.samples > 0) calibration.clicks += 1;
      }
    });
    clearTimeout(adaptTimer);
    adaptTimer = setTimeout(() => run(async () => {
      const r = await t.personalise();
      if (!r) return;
      calibration.personalised += 1;
      if (params.saveDataAcrossSessions) {
        await t.saveCalibration();
        calibration.saved += 1;
      }
    }), JOIN_GAP_MS);
  }

  const webgazer = {
    params,

    /**
     * Start the camera and the tracker; resolves with this object. `onFail` is called (and the
     * promise rejected) when the camera or the tracker cannot start.
     * @param {(err: any) => void} [onFail]
     */
    async begin(onFail = undefined) {
      paused = false;
      if (!tracker) {
        starting ??= start().finally(() => { starting = null; });
        try {
          await starting;
        } catch (err) {
          if (typeof onFail === 'function') onFail(err);
          throw err;
        }
      }
      return webgazer;
    },
    isReady: () => Boolean(tracker && tracker.status === 'running'),
    /** Stop calling the gaze listener and moving the dot; frames are still tracked, so that
     * getCurrentPrediction() answers (as WebGazer's does while paused, which jsPsych relies on). */
    pause() {
      paused = true;
      dot?.move(null);
      return webgazer;
    },
    resume() {
      paused = false;
      return webgazer;
    },
    async end() {
      flush();
      await work;
      const t = tracker;
      tracker = null;
      latest = null;
      webgazer.removeMouseEventListeners();
      preview?.remove();
      dot?.remove();
      preview = dot = null;
      if (t) await t.dispose();
      return webgazer;
    },
    stopVideo() {
      return webgazer.end();
    },

    setGazeListener(fn) {
      listener = fn;
      return webgazer;
    },
    clearGazeListener() {
      listener = null;
      return webgazer;
    },
    /** @returns {Promise<{x: number, y: number, t: number, state: string} | null>} */
    async getCurrentPrediction() {
      return latest ? { ...latest } : null;
    },

    /**
     * A calibration look at page px (x, y).
     * @param {number} x @param {number} y @param {'click' | 'move'} [eventType='click']
     */
    recordScreenPosition(x, y, eventType = 'click') {
      if (eventType !== 'click' || !tracker || !Number.isFinite(x) || !Number.isFinite(y)) return webgazer;
      const t = now();
      if (pending && (pending.x !== x || pending.y !== y || t - pending.toMs > JOIN_GAP_MS)) flush();
      if (!pending) pending = { x, y, fromMs: t, toMs: t, calls: 0 };
      pending.toMs = t;
      pending.calls += 1;
      clearTimeout(flushTimer);
      flushTimer = setTimeout(flush, JOIN_GAP_MS);
      return webgazer;
    },
    addMouseEventListeners() {
      if (!mouseHandler) {
        mouseHandler = (ev) => webgazer.recordScreenPosition(ev.clientX, ev.clientY, 'click');
        document.addEventListener('click', mouseHandler, true);
      }
      return webgazer;
    },
    removeMouseEventListeners() {
      if (mouseHandler) document.removeEventListener('click', mouseHandler, true);
      mouseHandler = null;
      return webgazer;
    },

    showVideo(on) {
      show.video = Boolean(on);
      params.showVideo = show.video;
      applyVisibility();
      return webgazer;
    },
    showVideoPreview(on) {
      params.showVideoPreview = Boolean(on);
      return webgazer.showVideo(on);
    },
    showFaceOverlay(on) {
      show.faceOverlay = Boolean(on);
      params.showFaceOverlay = show.faceOverlay;
      applyVisibility();
      return webgazer;
    },
    showFaceFeedbackBox(on) {
      show.faceFeedbackBox = Boolean(on);
      params.showFaceFeedbackBox = show.faceFeedbackBox;
      applyVisibility();
      return webgazer;
    },
    showPredictionPoints(on) {
      show.predictionPoints = Boolean(on);
      params.showGazeDot = show.predictionPoints;
      applyVisibility();
      return webgazer;
    },
    setVideoViewerSize(w) {
      params.videoViewerWidth = w;
      return webgazer;
    },
    setCameraConstraints(c) {
      params.camConstraints = c;
      return webgazer;
    },
    getVideoElementCanvas: () => null,

    saveDataAcrossSessions(on) {
      params.saveDataAcrossSessions = Boolean(on);
      return webgazer;
    },
    /** Forget the calibration (and delete the saved one). */
    clearData() {
      pending = null;
      const t = tracker;
      if (t) run(async () => {
        await t.resetCalibration();
        await t.clearCalibration();
      });
      calibration.points = calibration.clicks = calibration.personalised = 0;
      return webgazer;
    },

    setRegression: () => webgazer,
    setTracker: () => webgazer,
    applyKalmanFilter(on) {
      params.applyKalmanFilter = Boolean(on);
      return webgazer;
    },
    getRegression: () => [{ name: 'webeyetrack' }],
    /** WebGazer's tracker object; `predictionReady` is whether the last frame had a measured face. */
    getTracker: () => ({ name: 'webeyetrack', get predictionReady() { return Boolean(tracker?.lastSample?.headPose); } }),
    detectCompatibility: () => Boolean(globalThis.navigator?.mediaDevices?.getUserMedia),

    /** Not WebGazer's: the WebEyeTrack tracker underneath, and what calibration has received. */
    get webeyetrack() {
      return tracker;
    },
    get calibration() {
      return { ...calibration };
    },
    /** Resolves when the calibration work queued so far (points, personalisation, saving) is done. */
    settled() {
      flush();
      return new Promise((resolve) => setTimeout(resolve, JOIN_GAP_MS + 50)).then(() => work);
    },
  };
  return webgazer;
}
