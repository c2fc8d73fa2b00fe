// The participant page's consented recording task (study setting `recording`, off by default):
//
//   1. askRecordingConsent: the study's recording consent text, shown before the camera is opened
//      for it, with explicit accept / decline; declining leaves the session as it is (no video).
//   2. runRecordingTask: the dot tasks (grid, smooth pursuit, dots after head movements) while
//      MediaRecorder records the webcam track (WebM), one timeline row per displayed video frame
//      (requestVideoFrameCallback): the frame's time in the recording, the dot on the screen when
//      it was captured, the instruction, and the tracker's own sample for that frame.
//   3. the chunked resumable upload (recording_core.js RecordingUpload): every chunk is stored in
//      IndexedDB before it is sent; resumeStoredRecordings finishes what an earlier page load left.
//
// Nothing here runs unless the study enables recording and the participant accepts.

import { sampleState } from './gaze_source.js';
import {
  DisplayLog, HEAD_INSTRUCTIONS, IndexedDBRecordingStore, MemoryRecordingStore, RecordingUpload, TimelineBuilder,
  buildSchedule, detailOf, frameLookupTime, newRecordingUid, recordingApi, scheduleMs, sha256Text, targetAt,
  timelineFromParts, webmFrameTimestamps, concatBytes,
} from './recording_core.js';
import { classify } from './upload_queue.js';

const $ = (id) => document.getElementById(id);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const nextFrame = () => new Promise((r) => requestAnimationFrame(r));

/** MediaRecorder chunk length (ms): one PUT a second, ~0.3 MB at the bitrate below. */
export const TIMESLICE_MS = 1000;
/** Video bitrate asked of MediaRecorder (bit/s): the eyes must stay sharp in a 640 x 480 frame. */
export const VIDEO_BITS_PER_SECOND = 2_500_000;
/** WebM types in order of preference (VP8 first: every OpenCV/FFmpeg build decodes it). */
export const MIME_TYPES = ['video/webm;codecs=vp8', 'video/webm;codecs=vp9', 'video/webm'];

/** Why this browser cannot run the recording task (a sentence's end), or null when it can. */
export function recordingUnsupported() {
  if (!pickMimeType()) return 'cannot record WebM video';
  if (typeof globalThis.HTMLVideoElement?.prototype?.requestVideoFrameCallback !== 'function') return 'gives no video frame times (requestVideoFrameCallback)';
  return null;
}

/** The first WebM type this browser's MediaRecorder supports, or null. */
export function pickMimeType(MR = globalThis.MediaRecorder) {
  if (typeof MR !== 'function') return null;
  return MIME_TYPES.find((m) => (typeof MR.isTypeSupported === 'function' ? MR.isTypeSupported(m) : false)) ?? null;
}

/** The recordings store of this browser (IndexedDB, or memory where there is none). */
export async function openRecordingStore() {
  try {
    const s = new IndexedDBRecordingStore();
    await s.open();
    return s;
  } catch {
    return new MemoryRecordingStore();
  }
}

/**
 * The schedule's pace from the page's URL: ?rec_pace=0.1..1 (pilots and tests; default 1).
 * @param {URLSearchParams} params
 */
export function recordingPace(params) {
  const v = Number(params.get('rec_pace') ?? 1);
  return Number.isFinite(v) ? Math.max(0.1, Math.min(1, v)) : 1;
}

/**
 * Recordings an earlier page load left in this browser, their uploads started (empty when there
 * is none; the store is not even created then).
 */
export async function leftoverRecordings() {
  try {
    if (typeof indexedDB?.databases === 'function') {
      const dbs = await indexedDB.databases();
      if (!dbs.some((d) => d.name === 'webeyetrack-recordings')) return [];
    }
    const store = new IndexedDBRecordingStore();
    await store.open();
    return await resumeStoredRecordings({ store });
  } catch (err) {
    console.warn(`stored recordings could not be read: ${err.message}`);
    return [];
  }
}

/**
 * Wait for recording uploads, reporting progress through setText. Resolves false when one was
 * refused (its chunks stay stored; the text says why), true when all are complete.
 * @param {RecordingUpload[]} uploads @param {(text: string) => void} setText
 */
export async function waitForRecordingUploads(uploads, setText) {
  let ok = true;
  for (const [k, up] of uploads.entries()) {
    const tell = () => setText(`Uploading the video recording${uploads.length > 1 ? ` ${k + 1} of ${uploads.length}` : ''}: `
      + `${up.stats.sent} of ${up.stats.stored} part(s) sent${up.stats.lastError ? ` (retrying: ${up.stats.lastError})` : ''}…`);
    tell();
    const timer = setInterval(tell, 1000);
    try {
      await up.done();
    } catch (err) {
      ok = false;
      setText(`The video upload was refused (${err.message}). The video stays in this browser; please tell the researchers.`);
    } finally {
      clearInterval(timer);
    }
  }
  return ok;
}

/**
 * Show the recording consent step; resolves once the participant chose.
 * @param {{consent_text: string, tasks: string[]}} rec the study's public recording settings
 * @param {(step: string) => void} show the page's step switcher
 * @returns {Promise<{accepted: false} | {accepted: true, consent: {text_sha256: string, accepted: true, accepted_at_ms: number}}>}
 */
export async function askRecordingConsent(rec, show, { pace = 1 } = {}) {
  $('recording-consent-text').textContent = rec.consent_text;
  const secs = Math.round(scheduleMs(buildSchedule(rec.tasks ?? [], { pace })) / 1000);
  $('recording-duration').textContent = `about ${secs < 90 ? `${secs} seconds` : `${Math.round(secs / 60)} minutes`}`;
  show('recording-consent');
  const accepted = await new Promise((resolve) => {
    $('recording-yes').addEventListener('click', () => resolve(true), { once: true });
    $('recording-no').addEventListener('click', () => resolve(false), { once: true });
  });
  if (!accepted) return { accepted: false };
  return { accepted: true, consent: { text_sha256: await sha256Text(rec.consent_text), accepted: true, accepted_at_ms: Date.now() } };
}

/**
 * Finish the uploads an earlier page load left in storage (a reload or crash mid-upload, or
 * mid-recording: then the timeline ends with the last stored chunk). Returns the uploads started.
 * @param {{store: any, onState?: (s: object) => void, fetchImpl?: typeof fetch}} o
 */
export async function resumeStoredRecordings({ store, onState = () => {}, fetchImpl = globalThis.fetch }) {
  const uploads = [];
  for (const meta of await store.listMeta()) {
    if (meta.state === 'done') { await store.deleteRecording(meta.uid); continue; }
    if (meta.state === 'recording') {
      // cut off mid-recording: the stored rows, put on the stored file's frames where it can be read
      const tl = new TimelineBuilder();
      const { frames, events } = timelineFromParts(await store.listParts(meta.uid));
      tl.frames = frames;
      try {
        const chunks = await store.listChunks(meta.uid);
        tl.snapTo(webmFrameTimestamps(concatBytes(chunks.map((c) => c.bytes))).timestampsMs);
      } catch { /* rows keep their own times */ }
      await store.putMeta({ ...meta, state: 'stopped', timeline: { frames: tl.frames, events } });
    }
    const m = await store.getMeta(meta.uid);
    const up = await RecordingUpload.resume({ store, api: recordingApi(m.apiBase ?? '', m.token, fetchImpl), uid: m.uid, onState });
    up.start();
    uploads.push(up);
  }
  return uploads;
}

/**
 * The recording task on the full-screen stage. Resolves when the recording has stopped (its
 * upload goes on: `upload.done()`), or with {skipped} when nothing was recorded.
 * @param {object} o
 * @param {MediaStream} o.stream the webcam stream (its video track is recorded)
 * @param {{tasks: string[]}} o.recording the study's public recording settings
 * @param {{text_sha256: string, accepted: true, accepted_at_ms: number}} o.consent from askRecordingConsent
 * @param {string} o.token session token
 * @param {object} o.source the page's gaze source (its tracker's samples are the predictions)
 * @param {object} o.screen {width_cm, height_cm, width_px, height_px, camera_offset_cm: [x, y]}
 * @param {any} o.store recording store
 * @param {number} [o.pace] schedule pace (1: participants)
 * @param {string[]} [o.assumed] screen figures not measured ('screen_size', 'camera_offset'): events in the timeline
 * @param {(s: object) => void} [o.onState] upload progress
 * @param {AbortSignal | null} [o.signal] the participant left: the recording stops at once, and what was
 *   recorded is kept and uploaded as an interrupted recording (as after a reload mid-recording)
 * @returns {Promise<{skipped: string} | {uid: string, upload: RecordingUpload, summary: object}>}
 */
export async function runRecordingTask({ stream, recording, consent, token, source, screen, store = null, pace = 1, assumed = [], onState = () => {}, apiBase = '', signal = null }) {
  const track = stream?.getVideoTracks?.()[0];
  if (!track) return { skipped: 'no camera track to record' };
  const mimeType = pickMimeType();
  if (!mimeType) return { skipped: 'this browser cannot record WebM video' };
  if (typeof HTMLVideoElement.prototype.requestVideoFrameCallback !== 'function') return { skipped: 'this browser gives no video frame times (requestVideoFrameCallback)' };
  const steps = buildSchedule(recording.tasks ?? [], { pace });
  if (!steps.length) return { skipped: 'the study lists no recording tasks' };
  const settings = track.getSettings();
  const uid = newRecordingUid();
  const create = {
    consent, mime_type: mimeType, screen,
    device: {
      user_agent: navigator.userAgent.slice(0, 500), hardware_concurrency: navigator.hardwareConcurrency ?? null,
      video_width: settings.width ?? null, video_height: settings.height ?? null, frame_rate: settings.frameRate ?? null,
    },
  };
  const api = recordingApi(apiBase, token);
  // The server first: a refusal (recording off, consent text changed) means nothing is recorded.
  // A network error does not stop the task: the upload creates the recording once it can.
  const first = await api.create({ uid, ...create });
  if (!first.ok && classify(first.status) !== 'retry') return { skipped: `the server refused the recording: ${detailOf(first)}`, status: first.status };

  store ??= await openRecordingStore();
  const upload = await RecordingUpload.create({ store, api, meta: { uid, token, apiBase, create }, onState });
  upload.start();

  const video = document.createElement('video');
  video.muted = true;
  video.playsInline = true;
  video.dataset.role = 'recording';
  video.srcObject = stream;
  await video.play();

  const tl = new TimelineBuilder();
  const shown = new DisplayLog();
  const recorder = new MediaRecorder(stream, { mimeType, videoBitsPerSecond: VIDEO_BITS_PER_SECOND });
  let phase = 'pre'; // pre -> arming -> recording -> stopping -> stopped
  let firstFrame, stopped;
  const firstFrameSeen = new Promise((r) => { firstFrame = r; });
  const recorderStopped = new Promise((r) => { stopped = r; });
  const errors = [];
  recorder.onerror = (e) => { errors.push(String(e.error?.message ?? e.error ?? 'MediaRecorder error')); stopped(); };
  recorder.onstop = () => { tl.event(performance.now(), 'recorder_stop'); phase = 'stopped'; stopped(); };

  // Chunks: stored (with the rows that are final: older than 1.5 s, their predictions are in) in order.
  let chunks = Promise.resolve();
  let persistedFrames = 0, persistedEvents = 0;
  const takePart = (all) => {
    const last = tl.frames.length ? tl.frames[tl.frames.length - 1].media_time_ms : 0;
    let n = persistedFrames;
    while (n < tl.frames.length && (all || tl.frames[n].media_time_ms < last - 1500)) n += 1;
    const part = { frames: tl.frames.slice(persistedFrames, n).map((f) => structuredClone(f)), events: tl.events.slice(persistedEvents) };
    persistedFrames = n;
    persistedEvents = tl.events.length;
    return part;
  };
  recorder.ondataavailable = (e) => {
    if (!e.data || !e.data.size) return;
    const blob = e.data;
    const last = phase === 'stopped';
    chunks = chunks.then(async () => upload.addChunk(await blob.arrayBuffer(), takePart(last))).catch((err) => errors.push(`storing a chunk: ${err.message}`));
  };

  const onFrame = (now, md) => {
    if (phase === 'stopped') return;
    video.requestVideoFrameCallback(onFrame);
    if (phase === 'pre') { tl.preFrame(md.mediaTime); return; }
    if (phase === 'arming') {
      // start() inside this frame's callback: the next frame the camera delivers is the recording's first
      recorder.start(TIMESLICE_MS);
      tl.armed(md.mediaTime);
      tl.event(performance.now(), 'recorder_start', mimeType);
      for (const a of assumed) tl.event(performance.now(), `${a}_assumed`, a === 'camera_offset' ? 'camera 1 cm above the top centre of the window' : 'not measured: 96 CSS px per inch');
      phase = 'recording';
      return;
    }
    const t = frameLookupTime(now, md);
    const row = tl.frame(md.mediaTime, t, shown.at(t));
    if (row && row.i === 0) firstFrame();
    if (phase === 'stopping') { recorder.stop(); phase = 'stopping-sent'; }
  };
  video.requestVideoFrameCallback(onFrame);

  // The tracker's samples for the frames (by media time); any other source by its clock.
  const okNum = (v) => (Number.isFinite(v) ? Math.max(-2, Math.min(2, v)) : null);
  const pred = (s) => { const st = sampleState(s); return { state: st, x: st === 'ok' ? okNum(s.x) : null, y: st === 'ok' ? okNum(s.y) : null }; };
  let predictions = 0;
  const unsubscribe = source?.tracker?.onGaze
    ? source.tracker.onGaze((s) => { if (tl.predictionAtMediaTime(s.t, pred(s))) predictions += 1; })
    : source?.onGaze?.((s) => { if (tl.predictionAtClock(s.t_ms, pred(s))) predictions += 1; });

  const stage = $('stage');
  const dot = $('target');
  const text = $('recording-instruction');
  stage.hidden = false;
  dot.classList.remove('visible');
  await sleep(500); // a few frames to learn the camera's frame interval
  phase = 'arming';
  await Promise.race([firstFrameSeen, sleep(5000)]);
  if (!tl.started) {
    phase = 'stopped';
    try { recorder.stop(); } catch { /* not started */ }
    await upload.stop();
    await store.deleteRecording(uid);
    return { skipped: 'the camera delivered no frame to record' };
  }

  // The schedule: every change is drawn in an animation frame and logged at that frame's time.
  const draw = (ts, step, target) => {
    if (target) {
      dot.style.left = `${(target[0] + 0.5) * 100}%`;
      dot.style.top = `${(target[1] + 0.5) * 100}%`;
      dot.classList.add('visible');
    } else dot.classList.remove('visible');
    text.hidden = step?.kind !== 'instruction';
    if (step?.kind === 'instruction') text.textContent = HEAD_INSTRUCTIONS[step.instruction];
    shown.add(ts, { task: step?.task ?? null, target, instruction: step?.instruction ?? null });
  };
  let lastTask = null;
  for (const step of steps) {
    if (signal?.aborted) break;
    const t0 = await nextFrame();
    if (step.task !== lastTask) { tl.event(t0, 'task_start', step.task); lastTask = step.task; }
    if (step.kind === 'instruction') tl.event(t0, 'instruction', step.instruction);
    if (step.kind === 'pursuit') {
      for (let ts = t0; ts - t0 < step.durationMs && !signal?.aborted; ts = await nextFrame()) draw(ts, step, targetAt(step, ts - t0));
    } else {
      draw(t0, step, targetAt(step, 0));
      const until = t0 + step.durationMs;
      while (!signal?.aborted && performance.now() < until) await sleep(Math.min(100, until - performance.now()));
    }
  }
  draw(await nextFrame(), null, null);
  if (signal?.aborted) {
    // the participant left: stop now (the camera is about to be switched off), keep what was recorded
    tl.event(performance.now(), 'aborted', 'the participant left the study');
    phase = 'stopping-sent';
    try { if (recorder.state !== 'inactive') recorder.stop(); } catch { /* already stopped */ }
  } else {
    tl.event(performance.now(), 'tasks_end');
    await sleep(300);
    phase = 'stopping';
  }
  await Promise.race([recorderStopped, sleep(5000).then(() => { if (recorder.state !== 'inactive') recorder.stop(); return recorderStopped; })]);
  await sleep(200); // the tracker's last samples
  unsubscribe?.();
  video.srcObject = null;
  text.hidden = true;
  await chunks;

  // Put every row on its decoded frame's timestamp (read from the recorded file itself).
  const stored = await store.listChunks(uid);
  let alignment;
  try {
    const webm = webmFrameTimestamps(concatBytes(stored.map((c) => c.bytes)));
    alignment = { rows: tl.frames.length, ...tl.snapTo(webm.timestampsMs) };
  } catch (err) {
    alignment = { error: err.message };
  }
  tl.event(performance.now(), 'aligned', Object.entries(alignment).map(([k, v]) => `${k}=${v}`).join(' '));
  for (const e of errors) tl.event(performance.now(), 'error', e);
  const summary = { uid, mimeType, frames: tl.frames.length, predictions: tl.frames.filter((f) => f.prediction).length, samplesMatched: predictions, chunks: stored.length, bytes: stored.reduce((a, c) => a + c.bytes.byteLength, 0), alignment, errors };
  globalThis.webeyetrackRecording = summary; // what was recorded, for the researcher's pilots and the tests (no video)
  upload.finish(tl.toJSON()).catch(() => {}); // awaited by the page through upload.done()
  return { uid, upload, summary };
}
