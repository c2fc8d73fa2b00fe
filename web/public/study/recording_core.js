// The recording task's logic without a DOM: the dot schedule, the per-frame timeline, the WebM
// frame-timestamp reader, and the resumable chunk upload (durable store + sender). Imported by
// recording_task.js (the page side) and by the unit tests (web/test/unit/recording_core.test.js).
//
// Coordinates: targets are normalised, screen centre (0, 0), +x right, +y down, on-screen range
// [-0.5, 0.5]. Times in ms. A recording's own clock (`media_time_ms`) starts at 0 on the recording's
// first video frame and is the timestamp a WebM decoder reports for that frame.
//
// Upload: every MediaRecorder chunk is written to durable storage (IndexedDB) BEFORE any attempt to
// send it; a single sender PUTs the chunks in index order with their SHA-256 and retries network
// errors, 5xx and 429 with the gaze queue's backoff (upload_queue.js classify/backoffMs). After a
// reload the stored chunks and the session token are read back, the server's state is asked, and
// only what it lacks is sent; then `complete` carries the timeline. The stored copy is deleted only
// once the server has confirmed the complete recording (same byte count, same SHA-256).

import { backoffMs, classify, idKeyRange, idbTx, openIdb } from './upload_queue.js';

/** The tasks a study can list (study setting recording.tasks), in the order they run. */
export const RECORDING_TASKS = Object.freeze(['grid', 'pursuit', 'head']);

/** Head-movement instructions of the 'head' task: label -> what the participant is asked. */
export const HEAD_INSTRUCTIONS = Object.freeze({
  lean_in: 'Lean in towards the screen, about a hand\'s width, and stay there. Then follow the dots.',
  lean_back: 'Lean back, about a hand\'s width further away than usual, and stay there. Then follow the dots.',
  move_left: 'Move your head to the left, about a hand\'s width, keeping your face to the screen. Then follow the dots.',
  move_right: 'Move your head to the right, about a hand\'s width, keeping your face to the screen. Then follow the dots.',
});

/**
 * Default timings of the schedule (ms). `pace` in buildSchedule multiplies all of them.
 * gridDotMs: each of the 9 grid dots; pursuitHoldMs: the pursuit dot still at its start point;
 * pursuitMs: the moving part (a 2:3 Lissajous figure, periods pursuitPeriodMs x (2/3 of it));
 * instructionMs: an instruction alone on the screen before its dots; headDotMs: each dot after it.
 */
export const SCHEDULE_DEFAULTS = Object.freeze({
  gridDotMs: 1500, pursuitHoldMs: 1000, pursuitMs: 10000, pursuitPeriodMs: 5000,
  instructionMs: 3000, headDotMs: 1200,
});

const E = 0.4; // grid margin: the calibration grid's (gaze_source.js targetGrid)
/** The 9 grid dots, centre first, then an order with long jumps (no two neighbours in a row). */
export const GRID_TARGETS = Object.freeze([[0, 0], [-E, -E], [E, E], [E, -E], [-E, E], [0, -E], [0, E], [-E, 0], [E, 0]]
  .map((p) => Object.freeze(p)));
/** The dots after each head instruction (a different diagonal each time). */
const HEAD_DOTS = [[[0, 0], [-0.35, -0.3], [0.35, 0.3]], [[0, 0], [0.35, -0.3], [-0.35, 0.3]]];
/** Pursuit amplitude (normalised) in x and y. */
export const PURSUIT_AMPLITUDE = Object.freeze([0.38, 0.35]);

/**
 * @typedef {{task: 'grid'|'pursuit'|'head', kind: 'dot'|'pursuit'|'instruction', durationMs: number,
 *   target: [number, number]|null, instruction: string|null, periodMs?: number}} Step
 *   kind 'dot': a still dot at `target`; 'pursuit': a moving dot (targetAt); 'instruction': text, no dot.
 */

/**
 * The steps of the recording task for the study's `tasks` (any subset of RECORDING_TASKS, run in
 * that canonical order). `pace` (0.1 - 1) scales every duration: 1 for participants; pilots and
 * tests may run faster (?rec_pace= on the participant page).
 * @param {string[]} tasks
 * @param {{pace?: number, timings?: Partial<typeof SCHEDULE_DEFAULTS>}} [o]
 * @returns {Step[]}
 */
export function buildSchedule(tasks, { pace = 1, timings = {} } = {}) {
  if (!Array.isArray(tasks)) throw new TypeError('buildSchedule: tasks must be a list');
  const unknown = tasks.filter((t) => !RECORDING_TASKS.includes(t));
  if (unknown.length) throw new RangeError(`unknown recording task(s): ${unknown.join(', ')} (known: ${RECORDING_TASKS.join(', ')})`);
  if (!(pace >= 0.1 && pace <= 1)) throw new RangeError(`pace must be in [0.1, 1], got ${pace}`);
  const t = { ...SCHEDULE_DEFAULTS, ...timings };
  const ms = (v) => Math.round(v * pace);
  /** @type {Step[]} */
  const steps = [];
  for (const task of RECORDING_TASKS.filter((k) => tasks.includes(k))) {
    if (task === 'grid') {
      for (const p of GRID_TARGETS) steps.push({ task, kind: 'dot', durationMs: ms(t.gridDotMs), target: [p[0], p[1]], instruction: null });
    } else if (task === 'pursuit') {
      steps.push({ task, kind: 'dot', durationMs: ms(t.pursuitHoldMs), target: [0, 0], instruction: null });
      steps.push({ task, kind: 'pursuit', durationMs: ms(t.pursuitMs), target: null, instruction: null, periodMs: ms(t.pursuitPeriodMs) });
    } else {
      Object.keys(HEAD_INSTRUCTIONS).forEach((label, i) => {
        steps.push({ task, kind: 'instruction', durationMs: ms(t.instructionMs), target: null, instruction: label });
        for (const p of HEAD_DOTS[i % HEAD_DOTS.length]) steps.push({ task, kind: 'dot', durationMs: ms(t.headDotMs), target: [p[0], p[1]], instruction: label });
      });
    }
  }
  return steps;
}

/** Total duration of a schedule (ms). */
export function scheduleMs(steps) { return steps.reduce((a, s) => a + s.durationMs, 0); }

/**
 * Where the dot of `step` is `tMs` after the step began: [x, y] normalised, or null (no dot).
 * The pursuit path starts at the centre (where its still 'hold' dot was) and moves along
 * x = Ax sin(2 pi t / P), y = Ay sin(2 pi t / (2P/3)).
 * @param {Step} step @param {number} tMs
 * @returns {[number, number]|null}
 */
export function targetAt(step, tMs) {
  if (step.kind === 'dot') return [step.target[0], step.target[1]];
  if (step.kind === 'pursuit') {
    const p = step.periodMs;
    const tt = Math.max(0, Math.min(step.durationMs, tMs));
    return [PURSUIT_AMPLITUDE[0] * Math.sin((2 * Math.PI * tt) / p), PURSUIT_AMPLITUDE[1] * Math.sin((3 * Math.PI * tt) / p)];
  }
  return null;
}

/**
 * What was on the screen, over time: one entry per change (the page adds an entry in the
 * animation frame that draws it, at that frame's timestamp). `at(t)` is the last entry strictly
 * before t (or the initial blank screen): what is drawn in the animation frame of time T is painted
 * at the end of that frame, and a video frame callback of the same rendering step (same time T;
 * those callbacks run before the animation frame callbacks) saw the previous screen.
 */
export class DisplayLog {
  constructor() {
    /** @type {{t: number, task: string|null, target: [number, number]|null, instruction: string|null}[]} */
    this.entries = [];
  }

  /** @param {number} t performance.now() ms @param {{task: string|null, target: [number, number]|null, instruction: string|null}} what */
  add(t, what) {
    const last = this.entries[this.entries.length - 1];
    if (last && t < last.t) throw new RangeError(`DisplayLog: time went back (${t} < ${last.t})`);
    this.entries.push({ t, task: what.task ?? null, target: what.target ? [what.target[0], what.target[1]] : null, instruction: what.instruction ?? null });
  }

  at(t) {
    let lo = 0, hi = this.entries.length - 1, found = -1;
    while (lo <= hi) {
      const mid = (lo + hi) >> 1;
      if (this.entries[mid].t < t) { found = mid; lo = mid + 1; } else hi = mid - 1;
    }
    return found < 0 ? { t: -Infinity, task: null, target: null, instruction: null } : this.entries[found];
  }

  /** Drop entries before t except the one in force at t (keeps the log short). */
  prune(t) {
    let i = 0;
    while (i + 1 < this.entries.length && this.entries[i + 1].t < t) i += 1;
    if (i > 0) this.entries.splice(0, i);
  }
}

/**
 * The time a frame's dot is looked up at: the camera's capture time when the browser gives a
 * plausible one (requestVideoFrameCallback's captureTime, not after the callback and at most
 * 1 s before it), else the callback time.
 * @param {number} now the callback's time @param {{captureTime?: number}} meta
 */
export function frameLookupTime(now, meta) {
  const c = meta?.captureTime;
  return Number.isFinite(c) && c <= now && c >= now - 1000 ? c : now;
}

/** Median of positive finite values (null when there is none). */
function median(values) {
  const v = values.filter((x) => Number.isFinite(x) && x > 0).sort((a, b) => a - b);
  return v.length ? v[Math.floor(v.length / 2)] : null;
}

/** How far (ms) a row may be from the WebM timestamp of its frame: truncation to ms, plus float noise. */
export const SNAP_TOLERANCE_MS = 1.5;

/**
 * The per-frame timeline of one recording, built from requestVideoFrameCallback calls on a video
 * that plays the recorded track.
 *
 * Alignment (measured in Chromium, docs/study/recording.md "Browser side"): MediaRecorder's WebM
 * timestamps are the track's frame timestamps (rVFC's mediaTime) minus the first recorded frame's,
 * truncated to whole ms; and when start() is called inside a frame callback (`armed`), the first
 * recorded frame is, as a rule, the next frame the camera delivers. While recording, rows are timed
 * from the first frame presented after the armed one. `snapTo(webmTimestamps)` then settles frame 0
 * from the recorded file itself: of the candidates (one of the first presented frames is frame 0,
 * or frame 0 was never presented), the one under which the most presented frames land exactly on a
 * WebM timestamp; then every row is put on its frame in the file (`i`, `media_time_ms`).
 */
export class TimelineBuilder {
  constructor() {
    /** @type {{i: number, media_time_ms: number, task: string|null, target: [number, number]|null, instruction: string|null, prediction: {state: string, x: number|null, y: number|null}|null}[]} */
    this.frames = [];
    /** @type {{t: number, kind: string, label: string}[]} events on the performance.now() clock */
    this._events = [];
    this._mts = []; // each row's media time (s), as the video reported it
    this._preIntervals = [];
    this._lastPreMt = null;
    this._armedMt = null;
    this.mt0 = null; // media time (s) of the recording's first frame
    this.lookup0 = null; // lookup time (performance.now ms) of frame 0: the events' origin
    this._lookupFirst = null; // lookup time of the first row
    this._byMt = new Map(); // rounded media time (0.1 ms) -> frame index, for predictions
  }

  /** A frame seen before the recorder started (learns the camera's frame interval). */
  preFrame(mediaTime) {
    if (this._lastPreMt !== null) this._preIntervals.push((mediaTime - this._lastPreMt) * 1000);
    this._lastPreMt = mediaTime;
    if (this._preIntervals.length > 60) this._preIntervals.shift();
  }

  /** The recorder's start() was called in the callback of the frame with this media time (s). */
  armed(mediaTime) { this._armedMt = mediaTime; }

  get started() { return this.mt0 !== null; }

  /** The camera's frame interval (ms): the median over the frames seen (null if unknown). */
  get intervalMs() {
    const own = [];
    for (let k = 1; k < Math.min(this._mts.length, 61); k++) own.push((this._mts[k] - this._mts[k - 1]) * 1000);
    return median([...this._preIntervals, ...own]);
  }

  /**
   * A frame presented while recording. Returns the row, or null for a frame that is not the
   * recording's (the armed frame and earlier) or one seen already.
   * @param {number} mediaTime rVFC metadata.mediaTime (s)
   * @param {number} lookupT frameLookupTime(now, metadata)
   * @param {{task: string|null, target: [number, number]|null, instruction: string|null}} shown DisplayLog.at(lookupT)
   */
  frame(mediaTime, lookupT, shown) {
    if (this._armedMt === null) throw new Error('TimelineBuilder.frame before armed()');
    if (mediaTime <= this._armedMt) return null;
    const lastMt = this._mts[this._mts.length - 1];
    if (lastMt !== undefined && mediaTime <= lastMt) return null; // the same frame again
    if (this.mt0 === null) {
      this.mt0 = mediaTime;
      this.lookup0 = lookupT;
      this._lookupFirst = lookupT;
    }
    const row = {
      i: this.frames.length,
      media_time_ms: Math.round((mediaTime - this.mt0) * 1e6) / 1000,
      task: shown.task ?? null,
      target: shown.target ? [shown.target[0], shown.target[1]] : null,
      instruction: shown.instruction ?? null,
      prediction: null,
    };
    this.frames.push(row);
    this._mts.push(mediaTime);
    this._byMt.set(Math.round(mediaTime * 1e4), row.i);
    return row;
  }

  /**
   * The tracker's sample for a frame, by the frame's media time (the tracker's GazeSample.t is
   * the media time of the frame it processed, ms). Returns true when a row took it.
   */
  predictionAtMediaTime(tMs, prediction) {
    let idx = this._byMt.get(Math.round(tMs * 10));
    if (idx === undefined) idx = this._byMt.get(Math.round(tMs * 10) - 1) ?? this._byMt.get(Math.round(tMs * 10) + 1);
    if (idx === undefined) return false;
    this.frames[idx].prediction = prediction;
    return true;
  }

  /**
   * A sample stamped on the performance.now() clock (a gaze source without media times): the
   * latest row whose lookup time is at or before t, within one frame interval.
   */
  predictionAtClock(tMs, prediction) {
    if (this.lookup0 === null || !this.frames.length) return false;
    const rel = tMs - this.lookup0;
    const iv = this.intervalMs ?? 1000 / 30;
    for (let k = this.frames.length - 1; k >= 0 && k >= this.frames.length - 120; k--) {
      const f = this.frames[k];
      if (f.media_time_ms <= rel) {
        if (rel - f.media_time_ms > iv || f.prediction) return false;
        f.prediction = prediction;
        return true;
      }
    }
    return false;
  }

  /** An event at performance.now() time t. */
  event(t, kind, label = '') { this._events.push({ t, kind: String(kind).slice(0, 50), label: String(label).slice(0, 200) }); }

  /** The events on the recording's clock: ms from frame 0's lookup time (events before it at 0). */
  get events() {
    const origin = this.lookup0 ?? 0;
    return this._events.map((e) => ({ t_ms: Math.max(0, Math.round((e.t - origin) * 1000) / 1000), kind: e.kind, label: e.label }));
  }

  /**
   * Settle frame 0 from the recorded file and put each row on its frame there: `i` becomes the
   * frame's index in the file, `media_time_ms` its WebM timestamp (the nearest within
   * SNAP_TOLERANCE_MS: a frame's WebM timestamp is its time truncated to whole ms, so its own is
   * less than 1 ms away and any other a frame interval; of two frames with the same timestamp, the
   * later: the display shows the newest of frames that arrive together). Rows with no frame there
   * (presented after the recorder's last frame) are dropped. Returns {snapped, dropped, maxAbsDeltaMs, webmFrames, unlisted, frame0}
   * (unlisted: frames of the file without a row, recorded but never presented; frame0: which
   * candidate was frame 0, 'presented+N' = the Nth presented frame after the armed one, 'unseen-N' = never presented).
   * @param {number[]} webmMs sorted frame timestamps of the recorded file
   */
  snapTo(webmMs) {
    if (this._mts.length !== this.frames.length) {
      // rows without their media times (stored parts of a cut-off recording): their own times
      this._mts = this.frames.map((f) => f.media_time_ms / 1000);
      this.mt0 = 0;
    }
    const frame0 = this._settleFrame0(webmMs);
    let j = 0, maxAbs = 0;
    const kept = [];
    const used = new Set();
    this.frames.forEach((f, k) => {
      const t = (this._mts[k] - this.mt0) * 1000;
      while (j + 1 < webmMs.length && Math.abs(webmMs[j + 1] - t) <= Math.abs(webmMs[j] - t)) j += 1;
      const d = webmMs.length ? webmMs[j] - t : Infinity;
      if (Math.abs(d) > SNAP_TOLERANCE_MS || used.has(j)) return;
      maxAbs = Math.max(maxAbs, Math.abs(d));
      used.add(j);
      kept.push({ ...f, i: j, media_time_ms: webmMs[j] });
    });
    const dropped = this.frames.length - kept.length;
    this.frames = kept;
    this._mts = [];
    this._byMt.clear();
    return { snapped: kept.length, dropped, maxAbsDeltaMs: Math.round(maxAbs * 1000) / 1000, webmFrames: webmMs.length, unlisted: webmMs.length - used.size, frame0 };
  }

  /** Choose frame 0's media time (sets mt0, lookup0); returns the chosen candidate's name. */
  _settleFrame0(webmMs) {
    if (!webmMs.length || !this._mts.length) return 'presented+0';
    const have = new Set(webmMs.map((t) => Math.round(t * 1000)));
    const floorMs = (x) => Math.round(Math.floor(x * 1000 + 1e-6) * 1000); // WebM truncates to whole ms
    const candidates = [];
    for (let a = 0; a < Math.min(4, this._mts.length); a++) candidates.push({ name: `presented+${a}`, mt0: this._mts[a] });
    for (let m = 1; m < Math.min(4, webmMs.length); m++) candidates.push({ name: `unseen-${m}`, mt0: this._mts[0] - (webmMs[m] + 0.5) / 1000 });
    let best = null;
    for (const c of candidates) {
      if (this._armedMt !== null && c.mt0 <= this._armedMt) continue;
      let score = 0;
      for (const mt of this._mts) if (have.has(floorMs(mt - c.mt0))) score += 1;
      if (!best || score > best.score) best = { ...c, score };
    }
    if (!best) return 'presented+0';
    const shift = (best.mt0 - this.mt0) * 1000;
    this.mt0 = best.mt0;
    if (this._lookupFirst !== null) this.lookup0 = this._lookupFirst - (this._mts[0] - this.mt0) * 1000;
    if (best.name !== 'presented+0') this.event(this.lookup0 ?? 0, 'frame0_settled', `${best.name}: ${best.score} of ${this._mts.length} presented frames on the file's timestamps; rows moved ${(-shift).toFixed(1)} ms`);
    return best.name;
  }

  /** The contract's timeline object. */
  toJSON() { return { frames: this.frames, events: this.events }; }
}

// ---------------------------------------------------------------------------------------------
// WebM frame timestamps

const EBML_CONTAINERS = new Set([0x18538067, 0x1f43b675, 0xa0, 0x1549a966]); // Segment, Cluster, BlockGroup, Info
const UNKNOWN = -1;

function readVint(buf, pos, keepMarker) {
  const first = buf[pos];
  if (first === undefined) return null;
  let len = 1;
  while (len <= 8 && !(first & (0x80 >> (len - 1)))) len += 1;
  if (len > 8 || pos + len > buf.length) return null;
  let value = keepMarker ? first : first & (0xff >> len);
  let allOnes = value === (0xff >> len);
  for (let k = 1; k < len; k++) {
    value = value * 256 + buf[pos + k];
    if (buf[pos + k] !== 0xff) allOnes = false;
  }
  return { value: !keepMarker && allOnes ? UNKNOWN : value, len };
}

function readUint(buf, pos, size) {
  let v = 0;
  for (let k = 0; k < size; k++) v = v * 256 + buf[pos + k];
  return v;
}

/**
 * The frame timestamps (ms, as a decoder reports them) of the video track of a WebM file (or of
 * the prefix of one: a recording cut off by a reload). Reads Cluster timecodes and SimpleBlock /
 * Block headers; unknown-size Segments and Clusters (MediaRecorder writes them) are entered.
 * A recording has one track (video, no audio); blocks of several tracks are an error.
 * @param {Uint8Array} buf
 * @returns {{timestampsMs: number[], timecodeScaleNs: number, truncated: boolean}}
 */
export function webmFrameTimestamps(buf) {
  if (!(buf instanceof Uint8Array)) throw new TypeError('webmFrameTimestamps needs a Uint8Array');
  if (readUint(buf, 0, 4) !== 0x1a45dfa3) throw new Error('not a WebM/EBML file (no EBML header)');
  let pos = 0, cluster = null, scale = 1e6, truncated = false;
  const out = [];
  while (pos < buf.length) {
    const id = readVint(buf, pos, true);
    if (!id) { truncated = true; break; }
    const size = readVint(buf, pos + id.len, false);
    if (!size) { truncated = true; break; }
    const body = pos + id.len + size.len;
    if (EBML_CONTAINERS.has(id.value)) { pos = body; continue; }
    if (size.value === UNKNOWN) throw new Error(`WebM: element 0x${id.value.toString(16)} of unknown size is not a container`);
    if (body + size.value > buf.length) { truncated = true; break; }
    if (id.value === 0x2ad7b1) scale = readUint(buf, body, size.value); // TimecodeScale (ns)
    else if (id.value === 0xe7) cluster = readUint(buf, body, size.value); // Cluster Timecode
    else if (id.value === 0xa3 || id.value === 0xa1) {
      const track = readVint(buf, body, false);
      const rel = (buf[body + track.len] << 8) | buf[body + track.len + 1];
      const relSigned = rel & 0x8000 ? rel - 0x10000 : rel;
      if (cluster === null) throw new Error('WebM: a block before any Cluster timecode');
      out.push({ track: track.value, ms: ((cluster + relSigned) * scale) / 1e6 });
    }
    pos = body + size.value;
  }
  const tracks = new Set(out.map((b) => b.track));
  if (tracks.size > 1) throw new Error(`WebM: blocks of ${tracks.size} tracks; a recording has one (video only)`);
  return { timestampsMs: out.map((b) => b.ms).sort((a, b) => a - b), timecodeScaleNs: scale, truncated };
}

// ---------------------------------------------------------------------------------------------
// Hashing

/** Lower-case hex SHA-256 of bytes (crypto.subtle). @param {ArrayBuffer|Uint8Array} bytes */
export async function sha256Hex(bytes) {
  const d = new Uint8Array(await globalThis.crypto.subtle.digest('SHA-256', bytes));
  return Array.from(d, (b) => b.toString(16).padStart(2, '0')).join('');
}

/** SHA-256 (hex) of a text's UTF-8 bytes: the consent record's text_sha256. */
export function sha256Text(text) { return sha256Hex(new TextEncoder().encode(String(text))); }

/** Concatenate byte chunks. @param {(ArrayBuffer|Uint8Array)[]} parts */
export function concatBytes(parts) {
  const arrs = parts.map((p) => (p instanceof Uint8Array ? p : new Uint8Array(p)));
  const out = new Uint8Array(arrs.reduce((a, p) => a + p.length, 0));
  let off = 0;
  for (const p of arrs) { out.set(p, off); off += p.length; }
  return out;
}

/** A recording uid: 8-64 chars of [A-Za-z0-9_-]. */
export function newRecordingUid() {
  return `r${globalThis.crypto.randomUUID().replace(/-/g, '')}`;
}

export const UID_RE = /^[A-Za-z0-9_-]{8,64}$/;

// ---------------------------------------------------------------------------------------------
// Durable storage of recordings

/**
 * @typedef {{uid: string, token: string, apiBase: string, create: object, state: 'recording'|'stopped'|'done',
 *   nextIndex: number, timeline?: {frames: object[], events: object[]}|null, createdAtMs: number}} RecordingMeta
 *   `create`: the body of POST .../recordings (consent record, screen, device, mime type);
 *   `token`: the session token, kept so that a reloaded page can finish the upload (deleted with the recording).
 * @typedef {{index: number, bytes: ArrayBuffer, sha256: string, sent: boolean}} StoredChunk
 */

/** In-memory recording store (tests, or a browser without IndexedDB): same interface as IndexedDBRecordingStore. */
export class MemoryRecordingStore {
  constructor() { this.meta = new Map(); this.chunks = new Map(); this.parts = new Map(); }
  async putMeta(meta) { this.meta.set(meta.uid, structuredClone(meta)); }
  async getMeta(uid) { const m = this.meta.get(uid); return m ? structuredClone(m) : null; }
  async listMeta() { return [...this.meta.values()].map((m) => structuredClone(m)); }
  /** The chunk, the meta (with nextIndex advanced) and a timeline part, in one write. */
  async putChunk(uid, chunk, meta, part = null) {
    this.chunks.set(`${uid}\u0000${chunk.index}`, structuredClone(chunk));
    if (part) this.parts.set(`${uid}\u0000${chunk.index}`, structuredClone(part));
    this.meta.set(uid, structuredClone(meta));
  }
  async markSent(uid, index) { const c = this.chunks.get(`${uid}\u0000${index}`); if (c) c.sent = true; }
  async listChunks(uid, { withBytes = true } = {}) {
    return [...this.chunks.entries()].filter(([k]) => k.startsWith(`${uid}\u0000`))
      .map(([, c]) => (withBytes ? structuredClone(c) : { index: c.index, sha256: c.sha256, sent: c.sent, size: c.bytes.byteLength }))
      .sort((a, b) => a.index - b.index);
  }
  async getChunk(uid, index) { const c = this.chunks.get(`${uid}\u0000${index}`); return c ? structuredClone(c) : null; }
  async listParts(uid) {
    return [...this.parts.entries()].filter(([k]) => k.startsWith(`${uid}\u0000`)).map(([k, p]) => [Number(k.split('\u0000')[1]), structuredClone(p)])
      .sort((a, b) => a[0] - b[0]).map(([, p]) => p);
  }
  async deleteRecording(uid) {
    this.meta.delete(uid);
    for (const m of [this.chunks, this.parts]) for (const k of [...m.keys()]) if (k.startsWith(`${uid}\u0000`)) m.delete(k);
  }
}

/** IndexedDB store `webeyetrack-recordings`: object stores meta (uid), chunks ([uid, index]), parts ([uid, index]). */
export class IndexedDBRecordingStore {
  constructor(name = 'webeyetrack-recordings', indexedDB = globalThis.indexedDB) {
    this.name = name;
    this.idb = indexedDB;
    this._db = null;
  }

  async open() {
    this._db ??= await openIdb(this.idb, this.name, (db) => {
      db.createObjectStore('meta', { keyPath: 'uid' });
      db.createObjectStore('chunks', { keyPath: ['uid', 'index'] });
      db.createObjectStore('parts', { keyPath: ['uid', 'index'] });
    });
    return this._db;
  }

  async _tx(stores, mode, fn) { return idbTx(await this.open(), stores, mode, fn); }

  async putMeta(meta) { return this._tx(['meta'], 'readwrite', (tx) => tx.objectStore('meta').put(meta)); }
  async getMeta(uid) {
    return this._tx(['meta'], 'readonly', (tx, done) => { const r = tx.objectStore('meta').get(uid); r.onsuccess = () => done(r.result ?? null); });
  }
  async listMeta() {
    return this._tx(['meta'], 'readonly', (tx, done) => { const r = tx.objectStore('meta').getAll(); r.onsuccess = () => done(r.result); });
  }
  async putChunk(uid, chunk, meta, part = null) {
    return this._tx(['chunks', 'meta', 'parts'], 'readwrite', (tx) => {
      tx.objectStore('chunks').put({ uid, ...chunk });
      if (part) tx.objectStore('parts').put({ uid, index: chunk.index, ...part });
      tx.objectStore('meta').put(meta);
    });
  }
  async markSent(uid, index) {
    return this._tx(['chunks'], 'readwrite', (tx) => {
      const s = tx.objectStore('chunks');
      const r = s.get([uid, index]);
      r.onsuccess = () => { if (r.result) s.put({ ...r.result, sent: true }); };
    });
  }
  async listChunks(uid, { withBytes = true } = {}) {
    return this._tx(['chunks'], 'readonly', (tx, done) => {
      const r = tx.objectStore('chunks').getAll(idKeyRange(uid));
      r.onsuccess = () => done(r.result.map(({ uid: _u, ...c }) => (withBytes ? c : { index: c.index, sha256: c.sha256, sent: c.sent, size: c.bytes.byteLength }))
        .sort((a, b) => a.index - b.index));
    });
  }
  async getChunk(uid, index) {
    return this._tx(['chunks'], 'readonly', (tx, done) => {
      const r = tx.objectStore('chunks').get([uid, index]);
      r.onsuccess = () => { if (!r.result) return done(null); const { uid: _u, ...c } = r.result; done(c); };
    });
  }
  async listParts(uid) {
    return this._tx(['parts'], 'readonly', (tx, done) => {
      const r = tx.objectStore('parts').getAll(idKeyRange(uid));
      r.onsuccess = () => done(r.result.sort((a, b) => a.index - b.index).map(({ uid: _u, index: _i, ...p }) => p));
    });
  }
  async deleteRecording(uid) {
    return this._tx(['meta', 'chunks', 'parts'], 'readwrite', (tx) => {
      tx.objectStore('meta').delete(uid);
      tx.objectStore('chunks').delete(idKeyRange(uid));
      tx.objectStore('parts').delete(idKeyRange(uid));
    });
  }
}

// ---------------------------------------------------------------------------------------------
// The server's recording API (contract: docs/study/recording.md)

/**
 * @typedef {{ok: boolean, status: number, body: any, retryAfterMs?: number}} ApiResult  status 0: network error
 */

/**
 * The participant recording endpoints with the session token.
 * @param {string} base e.g. '' (same origin) or 'http://127.0.0.1:8000'
 * @param {string} token session token
 */
export function recordingApi(base, token, fetchImpl = globalThis.fetch) {
  const root = `${base}/api/participant/session/recordings`;
  const call = async (method, url, body, headers = {}) => {
    try {
      const r = await fetchImpl(url, { method, headers: { Authorization: `Bearer ${token}`, ...headers }, body });
      let json = null;
      try { json = await r.json(); } catch { /* no body */ }
      const ra = Number(r.headers?.get?.('Retry-After'));
      return { ok: r.ok, status: r.status, body: json, retryAfterMs: Number.isFinite(ra) && ra > 0 ? ra * 1000 : undefined };
    } catch (err) {
      return { ok: false, status: 0, body: { detail: String(err?.message ?? err) } };
    }
  };
  const json = { 'Content-Type': 'application/json' };
  return {
    create: (body) => call('POST', root, JSON.stringify(body), json),
    state: (uid) => call('GET', `${root}/${encodeURIComponent(uid)}`),
    putChunk: (uid, index, bytes, sha) => call('PUT', `${root}/${encodeURIComponent(uid)}/chunks/${index}`, bytes,
      { 'Content-Type': 'application/octet-stream', 'X-Content-Sha256': sha }),
    complete: (uid, body) => call('POST', `${root}/${encodeURIComponent(uid)}/complete`, JSON.stringify(body), json),
  };
}

/** The server's error detail as one line. */
export function detailOf(r) {
  const d = r?.body?.detail;
  if (typeof d === 'string') return d;
  if (d !== undefined) return JSON.stringify(d).slice(0, 300);
  return r?.status ? `HTTP ${r.status}` : 'network error';
}

/** A refusal the upload cannot get past by retrying (the recording stays stored). */
export class UploadRefused extends Error {
  constructor(message, status) { super(message); this.name = 'UploadRefused'; this.status = status; }
}

/**
 * The resumable upload of one recording.
 *
 *   const up = await RecordingUpload.create({store, api, meta})  // new recording: meta written first
 *   up.start()                      // sender: creates the server record, sends stored chunks in order
 *   up.addChunk(bytes, part)        // each MediaRecorder chunk: stored, then sent
 *   await up.finish(timeline)       // stored; once every chunk is on the server, POST complete
 *
 *   await RecordingUpload.resume({store, api, uid}) // after a reload: the same from storage
 *
 * States reported through onState: {uid, stored, sent, bytes, retries, lastError, phase}.
 */
export class RecordingUpload {
  /**
   * @param {object} o
   * @param {MemoryRecordingStore|IndexedDBRecordingStore} o.store
   * @param {ReturnType<typeof recordingApi>} o.api
   * @param {RecordingMeta} o.meta
   */
  constructor({ store, api, meta, baseMs = 250, maxBackoffMs = 15000, onState = () => {}, timers = globalThis, random = Math.random }) {
    Object.assign(this, { store, api, meta, baseMs, maxBackoffMs, onState, timers, random });
    this.stats = { stored: 0, sent: 0, bytes: 0, retries: 0, lastError: null, phase: 'idle' };
    this._writes = Promise.resolve();
    this._wake = null;
    this._running = false;
    this._created = false;
    this._serverHas = new Set();
    this._finished = null;
    this.refused = null;
  }

  /** A new recording: its meta is stored before anything else. */
  static async create({ store, api, meta, ...rest }) {
    if (!UID_RE.test(meta.uid)) throw new RangeError(`recording uid must be 8-64 chars of [A-Za-z0-9_-], got ${meta.uid}`);
    const m = { state: 'recording', nextIndex: 0, timeline: null, createdAtMs: Date.now(), ...meta };
    await store.putMeta(m);
    return new RecordingUpload({ store, api, meta: m, ...rest });
  }

  /** A recording left in storage by an earlier page load. */
  static async resume({ store, api, uid, ...rest }) {
    const meta = await store.getMeta(uid);
    if (!meta) throw new Error(`no stored recording ${uid}`);
    const up = new RecordingUpload({ store, api, meta, ...rest });
    const chunks = await store.listChunks(uid, { withBytes: false });
    up.stats.stored = chunks.length;
    up.stats.bytes = chunks.reduce((a, c) => a + c.size, 0);
    return up;
  }

  get uid() { return this.meta.uid; }

  _emit(phase = this.stats.phase) { this.stats.phase = phase; this.onState({ uid: this.uid, ...this.stats }); }

  /**
   * Store one MediaRecorder chunk (numbered now, in call order) with the timeline rows that are
   * final so far; resolves once it is durable.
   * @param {ArrayBuffer|Uint8Array} bytes
   * @param {{frames: object[], events: object[]}|null} [part]
   */
  addChunk(bytes, part = null) {
    if (this.meta.state !== 'recording') throw new Error(`recording ${this.uid} is ${this.meta.state}: no more chunks`);
    const index = this.meta.nextIndex;
    this.meta = { ...this.meta, nextIndex: index + 1 };
    const meta = this.meta;
    this._writes = this._writes.then(async () => {
      const buf = bytes instanceof Uint8Array ? bytes.slice().buffer : bytes;
      const chunk = { index, bytes: buf, sha256: await sha256Hex(buf), sent: false };
      await this.store.putChunk(this.uid, chunk, meta, part);
      this.stats.stored += 1;
      this.stats.bytes += buf.byteLength;
      this._emit();
      this._kick();
    });
    return this._writes;
  }

  /** Store the final timeline (the recorder has stopped); the sender completes once all chunks are sent. */
  async finish(timeline) {
    await this._writes;
    this.meta = { ...this.meta, state: 'stopped', timeline };
    await this.store.putMeta(this.meta);
    this._kick();
    return this.done();
  }

  /** Resolves with the server's complete answer, or rejects with UploadRefused. */
  done() {
    if (!this._finished) {
      this._finished = new Promise((resolve, reject) => { this._resolve = resolve; this._reject = reject; });
      this._finished.catch(() => {}); // a refusal is reported to whoever awaits done(), and in stats
    }
    return this._finished;
  }

  start() {
    if (this._running) return;
    this._running = true;
    this.done();
    this._loop = this._sendLoop().catch((err) => {
      if (err instanceof UploadRefused && err.status === 0 && !this._running) { this._emit('stopped'); return; } // stop(): not a refusal
      this._running = false;
      this.refused = err;
      this.stats.lastError = err.message;
      this._emit('refused');
      this._reject(err);
    });
  }

  async stop() { this._running = false; this._kick(); await this._loop; }

  _kick() { if (this._wake) { const w = this._wake; this._wake = null; w(); } }

  _sleep(ms) {
    return new Promise((resolve) => {
      const t = this.timers.setTimeout(() => { this._wake = null; resolve(); }, ms);
      this._wake = () => { this.timers.clearTimeout(t); resolve(); };
    });
  }

  /**
   * One API call until it gets an answer that is not worth retrying (network errors, 5xx, 429, 408
   * are; 507, the study's storage limit, is not: retrying cannot make room).
   */
  async _call(fn, what) {
    for (let attempt = 0; ; attempt++) {
      const r = await fn();
      if (r.status === 507 || classify(r.status) !== 'retry') return r;
      this.stats.retries += 1;
      this.stats.lastError = `${what}: ${detailOf(r)}`;
      this._emit('retrying');
      if (!this._running) throw new UploadRefused('upload stopped', 0);
      await this._sleep(r.retryAfterMs ?? backoffMs(attempt, this.baseMs, this.maxBackoffMs, this.random));
      if (!this._running) throw new UploadRefused('upload stopped', 0);
    }
  }

  _refuse(r, what) {
    const msg = r.status === 507 ? `the study's storage for recordings is full: ${detailOf(r)}` : `${what} refused (HTTP ${r.status}): ${detailOf(r)}`;
    throw new UploadRefused(msg, r.status);
  }

  async _sendLoop() {
    while (this._running) {
      if (!this._created) {
        const r = await this._call(() => this.api.create({ uid: this.uid, ...this.meta.create }), 'create');
        if (!r.ok) this._refuse(r, 'the recording');
        this._serverHas = new Set(r.body?.chunks ?? []);
        this._created = true;
        if (r.body?.complete) { await this._completed(r.body); return; }
      }
      const stored = await this.store.listChunks(this.uid, { withBytes: false });
      const next = stored.find((c) => !this._serverHas.has(c.index));
      if (next) {
        const chunk = await this.store.getChunk(this.uid, next.index);
        this._emit('sending');
        const r = await this._call(() => this.api.putChunk(this.uid, chunk.index, chunk.bytes, chunk.sha256), `chunk ${chunk.index}`);
        if (!r.ok) this._refuse(r, `chunk ${chunk.index}`);
        this._serverHas.add(chunk.index);
        await this.store.markSent(this.uid, chunk.index);
        this.stats.sent = this._serverHas.size;
        this._emit();
        continue;
      }
      if (this.meta.state === 'stopped') {
        await this._complete(stored.length);
        return;
      }
      this._emit('waiting');
      await new Promise((resolve) => { this._wake = resolve; });
    }
  }

  async _complete(nChunks) {
    const chunks = await this.store.listChunks(this.uid);
    if (chunks.length !== nChunks || chunks.some((c, k) => c.index !== k)) throw new UploadRefused(`recording ${this.uid}: stored chunks are not 0..${nChunks - 1}`, 0);
    const sha = await sha256Hex(concatBytes(chunks.map((c) => c.bytes)));
    const body = { chunk_count: nChunks, sha256: sha, timeline: this.meta.timeline ?? { frames: [], events: [] } };
    this._emit('completing');
    for (let attempt = 0; attempt < 3; attempt++) {
      const r = await this._call(() => this.api.complete(this.uid, body), 'complete');
      if (r.ok) {
        if (r.body?.bytes !== undefined && r.body.bytes !== chunks.reduce((a, c) => a + c.bytes.byteLength, 0)) {
          throw new UploadRefused(`the server reports ${r.body.bytes} bytes for ${this.uid}, ${this.stats.bytes} were recorded`, r.status);
        }
        await this._completed(r.body);
        return;
      }
      if (r.status !== 409) this._refuse(r, 'complete');
      // chunks missing on the server (e.g. lost with a crash before its fsync): ask, resend, retry
      const st = await this._call(() => this.api.state(this.uid), 'state');
      if (!st.ok) this._refuse(st, 'state');
      const has = new Set(st.body?.chunks ?? []);
      const missing = chunks.filter((c) => !has.has(c.index));
      if (!missing.length) this._refuse(r, 'complete'); // all there, yet refused: the hash differs
      for (const c of missing) {
        const p = await this._call(() => this.api.putChunk(this.uid, c.index, c.bytes, c.sha256), `chunk ${c.index}`);
        if (!p.ok) this._refuse(p, `chunk ${c.index}`);
      }
    }
    throw new UploadRefused(`recording ${this.uid}: complete refused three times`, 409);
  }

  async _completed(body) {
    await this.store.deleteRecording(this.uid);
    this.meta = { ...this.meta, state: 'done' };
    this._running = false;
    this._emit('complete');
    this._resolve(body);
  }
}

/**
 * Timeline of a recording cut off by a reload: the stored parts, marked as interrupted.
 * @param {{frames: object[], events: object[]}[]} parts
 */
export function timelineFromParts(parts) {
  const frames = parts.flatMap((p) => p.frames ?? []);
  const events = parts.flatMap((p) => p.events ?? []);
  const last = frames.length ? frames[frames.length - 1].media_time_ms : 0;
  events.push({ t_ms: last, kind: 'interrupted', label: 'the page was reloaded or closed while recording; the timeline ends with the last stored chunk' });
  return { frames, events };
}
