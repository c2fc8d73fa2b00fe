// The recording task's logic (web/public/study/recording_core.js) without a browser: the dot
// schedule, the per-frame timeline and its alignment to the WebM's frame timestamps, the WebM
// reader, and the resumable chunk upload against a fake server that follows the contract of
// docs/study/recording.md (status codes, hashes, idempotent create/complete), with network
// failures, a "reload" (a new uploader on the same store) and a full study storage.

import assert from 'node:assert/strict';
import { createHash } from 'node:crypto';
import { test } from 'node:test';

import { targetGrid } from '../../public/study/gaze_source.js';
import {
  DisplayLog, GRID_TARGETS, SNAP_TOLERANCE_MS, HEAD_INSTRUCTIONS, MemoryRecordingStore, PURSUIT_AMPLITUDE, RECORDING_TASKS, RecordingUpload,
  TimelineBuilder, UploadRefused, buildSchedule, concatBytes, frameLookupTime, newRecordingUid, recordingApi, scheduleMs,
  sha256Hex, sha256Text, targetAt, timelineFromParts, webmFrameTimestamps, UID_RE,
} from '../../public/study/recording_core.js';
import { resumeStoredRecordings } from '../../public/study/recording_task.js';

const hex = (b) => createHash('sha256').update(b).digest('hex');

// ------------------------------------------------------------------------------ schedule

test('schedule: tasks in canonical order, the grid is the calibration grid, head instructions then dots', () => {
  const s = buildSchedule(['head', 'grid']);
  assert.deepEqual([...new Set(s.map((x) => x.task))], ['grid', 'head']);
  const grid = s.filter((x) => x.task === 'grid');
  assert.equal(grid.length, 9);
  const key = (p) => `${p[0]},${p[1]}`;
  assert.deepEqual(grid.map((x) => key(x.target)).sort(), targetGrid(9).map((p) => key([p.x, p.y])).sort());
  assert.deepEqual(grid[0].target, [0, 0]);
  // no two grid neighbours in a row: every jump is at least one grid step in x or y
  for (let k = 1; k < grid.length; k++) assert.ok(Math.hypot(grid[k].target[0] - grid[k - 1].target[0], grid[k].target[1] - grid[k - 1].target[1]) >= 0.4 - 1e-9);
  const head = s.filter((x) => x.task === 'head');
  assert.deepEqual(head.filter((x) => x.kind === 'instruction').map((x) => x.instruction), Object.keys(HEAD_INSTRUCTIONS));
  for (let k = 0; k < head.length; k += 4) {
    assert.equal(head[k].kind, 'instruction');
    assert.equal(head[k].target, null);
    for (const d of head.slice(k + 1, k + 4)) { assert.equal(d.kind, 'dot'); assert.equal(d.instruction, head[k].instruction); }
  }
  assert.deepEqual(RECORDING_TASKS, ['grid', 'pursuit', 'head']);
  assert.equal(GRID_TARGETS.length, 9);
});

test('schedule: pace scales every duration; bad tasks and paces are refused', () => {
  const full = buildSchedule(RECORDING_TASKS);
  const fast = buildSchedule(RECORDING_TASKS, { pace: 0.3 });
  assert.equal(full.length, fast.length);
  assert.equal(scheduleMs(full), 9 * 1500 + 1000 + 10000 + 4 * (3000 + 3 * 1200));
  full.forEach((st, k) => assert.equal(fast[k].durationMs, Math.round(st.durationMs * 0.3)));
  assert.throws(() => buildSchedule(['grid', 'saccades']), /unknown recording task\(s\): saccades/);
  assert.throws(() => buildSchedule(['grid'], { pace: 2 }), /pace must be in \[0.1, 1\]/);
  assert.throws(() => buildSchedule('grid'), /must be a list/);
  assert.deepEqual(buildSchedule([]), []);
});

test('pursuit: starts where its still dot was, stays on screen, moves smoothly', () => {
  const s = buildSchedule(['pursuit']);
  assert.equal(s[0].kind, 'dot');
  const p = s[1];
  assert.equal(p.kind, 'pursuit');
  assert.deepEqual(targetAt(p, 0), s[0].target);
  let maxStep = 0, maxX = 0, maxY = 0;
  let prev = targetAt(p, 0);
  for (let t = 1000 / 60; t <= p.durationMs; t += 1000 / 60) {
    const q = targetAt(p, t);
    maxStep = Math.max(maxStep, Math.hypot(q[0] - prev[0], q[1] - prev[1]));
    maxX = Math.max(maxX, Math.abs(q[0]));
    maxY = Math.max(maxY, Math.abs(q[1]));
    prev = q;
  }
  assert.ok(maxX <= PURSUIT_AMPLITUDE[0] + 1e-12 && maxX > 0.37, `x reaches ${maxX}`);
  assert.ok(maxY <= PURSUIT_AMPLITUDE[1] + 1e-12 && maxY > 0.34, `y reaches ${maxY}`);
  // at 60 Hz the dot never jumps: below 2 % of the screen per display frame
  assert.ok(maxStep < 0.02, `largest step ${maxStep}`);
  assert.equal(targetAt({ kind: 'instruction' }, 10), null);
});

// ------------------------------------------------------------------------------ timeline

test('DisplayLog: the entry in force at a time; time may not go back', () => {
  const log = new DisplayLog();
  assert.deepEqual(log.at(5).target, null);
  log.add(10, { task: 'grid', target: [0, 0], instruction: null });
  log.add(20, { task: 'grid', target: [0.4, 0.4], instruction: null });
  log.add(30, { task: null, target: null, instruction: null });
  assert.equal(log.at(9.99).task, null);
  assert.equal(log.at(10).task, null, 'a frame callback at the drawing frame\'s time saw the screen before it');
  assert.deepEqual(log.at(10.01).target, [0, 0]);
  assert.deepEqual(log.at(20).target, [0, 0]);
  assert.deepEqual(log.at(25).target, [0.4, 0.4]);
  assert.equal(log.at(31).target, null);
  assert.throws(() => log.add(29, { task: null, target: null }), /time went back/);
  log.prune(25);
  assert.equal(log.entries.length, 2);
  assert.deepEqual(log.at(25).target, [0.4, 0.4]);
});

test('frameLookupTime: captureTime when plausible, else the callback time', () => {
  assert.equal(frameLookupTime(100, { captureTime: 70 }), 70);
  assert.equal(frameLookupTime(100, { captureTime: 108 }), 100); // after the callback: not a capture time
  assert.equal(frameLookupTime(5000, { captureTime: 3000 }), 5000); // 2 s old: not this frame's
  assert.equal(frameLookupTime(100, {}), 100);
});

/** Frames of a 30 fps camera (media times in s, exact to the us) starting at `from`. */
const camera = (from, n, fps = 30) => Array.from({ length: n }, (_, k) => Math.round((from + k / fps) * 1e6) / 1e6);

test('timeline: frame 0 is the first frame after the armed one; rows carry the dot shown at capture', () => {
  const tl = new TimelineBuilder();
  const mts = camera(12.5, 40);
  for (const mt of mts.slice(0, 10)) tl.preFrame(mt);
  tl.armed(mts[9]);
  assert.throws(() => new TimelineBuilder().frame(1, 1, {}), /before armed/);
  const log = new DisplayLog();
  log.add(0, { task: 'grid', target: [0, 0], instruction: null });
  log.add(1000 + 10.5 * (1000 / 30), { task: 'grid', target: [0.4, -0.4], instruction: null });
  // the armed frame itself and earlier ones are not the recording's
  assert.equal(tl.frame(mts[9], 0, log.at(0)), null);
  for (let k = 10; k < 40; k++) {
    const capture = 1000 + k * (1000 / 30); // capture clock: performance.now()
    tl.frame(mts[k], capture, log.at(capture));
  }
  assert.equal(tl.frame(mts[39], 0, log.at(0)), null, 'a frame seen twice gives one row');
  assert.equal(tl.frames.length, 30);
  assert.equal(tl.mt0, mts[10]);
  assert.equal(tl.frames[0].media_time_ms, 0);
  assert.ok(Math.abs(tl.frames[1].media_time_ms - 1000 / 30) < 0.002, String(tl.frames[1].media_time_ms));
  assert.ok(Math.abs(tl.intervalMs - 1000 / 30) < 0.01);
  assert.deepEqual(tl.frames[0].target, [0, 0]); // frame 10: captured before the change at 10.5 frames
  assert.deepEqual(tl.frames[1].target, [0.4, -0.4]);
  assert.deepEqual(tl.frames.map((f) => f.i), [...Array(30).keys()]);
});

/** A camera with irregular frame times (a real webcam, or a busy machine): intervals 40-140 ms. */
function jitteryCamera(from, n, seed = 1) {
  let x = seed, t = from;
  const out = [];
  for (let k = 0; k < n; k++) {
    out.push(Math.round(t * 1e6) / 1e6);
    x = (x * 16807) % 2147483647;
    t += 0.04 + 0.1 * (x / 2147483647);
  }
  return out;
}
/** The file MediaRecorder writes from frame `first` on: ms from it, truncated. */
const webmOf = (mts, first, last = mts.length) => mts.slice(first, last).map((mt) => Math.floor((mt - mts[first]) * 1000 + 1e-6));
const blank = { task: null, target: null, instruction: null };

test('timeline: frame 0 settles from the file: first presented, never presented, or a late recorder', () => {
  const mts = jitteryCamera(4, 60);
  const run = (presented, webm) => {
    const tl = new TimelineBuilder();
    for (const k of [0, 1, 2, 3, 4]) tl.preFrame(mts[k]);
    tl.armed(mts[4]);
    for (const k of presented) tl.frame(mts[k], 1000 + k * 70, blank);
    return { tl, r: tl.snapTo(webm) };
  };
  const all = [...Array(55).keys()].map((k) => k + 5);
  // (a) the usual case: the first frame after the armed one is frame 0 (irregular intervals: no gap rule may fire)
  let { tl, r } = run(all, webmOf(mts, 5));
  assert.equal(r.frame0, 'presented+0');
  assert.deepEqual([r.snapped, r.dropped, r.unlisted], [55, 0, 0]);
  assert.ok(r.maxAbsDeltaMs < 1);
  tl.frames.forEach((f, k) => assert.equal(f.i, k));
  // (b) the display skipped frame 0 (and frame 9): rows are put on file frames 1, 2, ...
  ({ tl, r } = run(all.filter((k) => k !== 5 && k !== 9), webmOf(mts, 5)));
  assert.equal(r.frame0, 'unseen-1');
  assert.deepEqual([r.snapped, r.dropped, r.unlisted], [53, 0, 2]);
  assert.deepEqual(tl.frames.slice(0, 4).map((f) => f.i), [1, 2, 3, 5]);
  assert.equal(tl.events.find((e) => e.kind === 'frame0_settled').t_ms, 0);
  // (c) the recorder connected late: the file starts one frame after the first presented one
  ({ tl, r } = run(all, webmOf(mts, 6, 58)));
  assert.equal(r.frame0, 'presented+1');
  assert.deepEqual([r.snapped, r.dropped, r.unlisted], [52, 3, 0]);
  tl.frames.forEach((f) => assert.equal(f.media_time_ms, webmOf(mts, 6)[f.i]));
  assert.throws(() => new TimelineBuilder().frame(1, 1, {}), /before armed/);
});

test('timeline: predictions by media time (the tracker) or by clock (other sources); events on the recording clock', () => {
  const tl = new TimelineBuilder();
  const mts = camera(1, 12);
  tl.preFrame(mts[0]);
  tl.preFrame(mts[1]);
  tl.armed(mts[1]);
  tl.event(90, 'recorder_start', 'video/webm');
  for (let k = 2; k < 12; k++) tl.frame(mts[k], 100 + (k - 2) * 33.333, { task: 'grid', target: [0, 0], instruction: null });
  const p = { state: 'ok', x: 0.1, y: -0.2 };
  assert.equal(tl.predictionAtMediaTime(mts[4] * 1000, p), true);
  assert.deepEqual(tl.frames[2].prediction, p);
  assert.equal(tl.predictionAtMediaTime(mts[4] * 1000 + 7, p), false, 'a time between frames is not a frame');
  assert.equal(tl.predictionAtClock(100 + 5 * 33.333 + 4, p), true);
  assert.deepEqual(tl.frames[5].prediction, p);
  assert.equal(tl.predictionAtClock(100 + 5 * 33.333 + 5, p), false, 'that frame has its sample already');
  assert.equal(tl.frames.filter((f) => f.prediction).length, 2);
  tl.event(200, 'task_start', 'grid');
  assert.deepEqual(tl.events.map((e) => [e.kind, e.t_ms]), [['recorder_start', 0], ['task_start', 100]]);
  const json = JSON.parse(JSON.stringify(tl));
  assert.equal(json.frames.length, 10);
  assert.equal(json.events.length, 2);
});

test('timeline: snapTo puts rows on the file\'s frames, drops rows the file does not have, counts frames never presented', () => {
  const tl = new TimelineBuilder();
  const mts = camera(7, 40);
  for (const mt of mts.slice(0, 5)) tl.preFrame(mt);
  tl.armed(mts[4]);
  const shown = { task: 'pursuit', target: [0.1, 0.1], instruction: null };
  for (let k = 5; k < 40; k++) if (k !== 20) tl.frame(mts[k], k, shown); // frame 20 never presented
  // the file: frames 5..37 (the recorder stopped before 38), timestamps truncated to ms as MediaRecorder writes them
  const webm = mts.slice(5, 38).map((mt) => Math.floor((mt - mts[5]) * 1000 + 1e-6));
  const r = tl.snapTo(webm);
  assert.deepEqual(r, { snapped: 32, dropped: 2, maxAbsDeltaMs: r.maxAbsDeltaMs, webmFrames: 33, unlisted: 1, frame0: 'presented+0' });
  assert.ok(r.maxAbsDeltaMs < 1 && SNAP_TOLERANCE_MS < 1000 / 30 / 2, String(r.maxAbsDeltaMs));
  tl.frames.forEach((f) => assert.equal(f.media_time_ms, webm[f.i]));
  assert.ok(!tl.frames.some((f) => f.i === 15), 'no row for the frame never presented');
  assert.equal(tl.frames[tl.frames.length - 1].i, 32);
  // a frame presented 25 ms after the file's last one (a busy camera's next frame, not recorded)
  // is not put on it: a row's own WebM timestamp is less than 1 ms away
  const tl2 = new TimelineBuilder();
  tl2.preFrame(1);
  tl2.armed(1);
  for (const mt of [1.1, 1.15, 1.175]) tl2.frame(mt, 0, shown);
  const r2 = tl2.snapTo([0, 50]);
  assert.deepEqual([r2.snapped, r2.dropped], [2, 1]);
  assert.deepEqual(tl2.frames.map((f) => f.i), [0, 1]);
});

// ------------------------------------------------------------------------------ WebM reader

/** A minimal EBML writer: element = id bytes + size vint + body. */
function el(id, body, { unknown = false } = {}) {
  const idBytes = [];
  for (let v = id; v > 0; v = Math.floor(v / 256)) idBytes.unshift(v & 0xff);
  const b = body instanceof Uint8Array ? body : Uint8Array.from(body);
  const size = unknown ? [0x01, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff] : [0x40 | (b.length >> 8), b.length & 0xff]; // 2-byte vint
  return concatBytes([Uint8Array.from(idBytes), Uint8Array.from(size), b]);
}
const uint = (v, n) => Array.from({ length: n }, (_, k) => (v >> (8 * (n - 1 - k))) & 0xff);
const block = (rel, track = 1) => el(0xa3, [0x80 | track, (rel >> 8) & 0xff, rel & 0xff, 0x80, 1, 2, 3, 4]);

function fakeWebm(clusters, { scale = 1000000 } = {}) {
  const head = el(0x1a45dfa3, el(0x4282, [...'webm'].map((c) => c.charCodeAt(0))));
  const info = el(0x1549a966, concatBytes([el(0x2ad7b1, uint(scale, 3)), el(0x4d80, [...'Chrome'].map((c) => c.charCodeAt(0)))]));
  const tracks = el(0x1654ae6b, el(0xae, concatBytes([el(0xd7, [1]), el(0x83, [1])])));
  const body = [info, tracks, el(0xec, [0, 0, 0])]; // + a Void element
  for (const [tc, rels] of clusters) body.push(el(0x1f43b675, concatBytes([el(0xe7, uint(tc, 2)), ...rels.map((r) => block(r))]), { unknown: true }));
  return concatBytes([head, el(0x18538067, concatBytes(body), { unknown: true })]);
}

test('webmFrameTimestamps: blocks of unknown-size clusters, a cut-off file, and what is not a WebM', () => {
  const buf = fakeWebm([[0, [0, 33, 66]], [100, [0, 33, 66]], [1000, [-5, 0]]]);
  const r = webmFrameTimestamps(buf);
  assert.deepEqual(r.timestampsMs, [0, 33, 66, 100, 133, 166, 995, 1000]);
  assert.equal(r.timecodeScaleNs, 1e6);
  assert.equal(r.truncated, false);
  const cut = webmFrameTimestamps(buf.subarray(0, buf.length - 5));
  assert.equal(cut.truncated, true);
  assert.deepEqual(cut.timestampsMs, [0, 33, 66, 100, 133, 166, 995]);
  assert.deepEqual(webmFrameTimestamps(fakeWebm([[10, [0, 1]]], { scale: 500000 })).timestampsMs, [5, 5.5]);
  assert.throws(() => webmFrameTimestamps(Uint8Array.from([0, 1, 2, 3, 4])), /not a WebM/);
  assert.throws(() => webmFrameTimestamps([1, 2]), /Uint8Array/);
});

// ------------------------------------------------------------------------------ upload

test('hashes and uids: the consent text hash is the SHA-256 of its UTF-8 bytes', async () => {
  const text = 'Video of my face — für die Forschung';
  assert.equal(await sha256Text(text), hex(Buffer.from(text, 'utf8')));
  assert.equal(await sha256Hex(new Uint8Array([1, 2, 3])), hex(Buffer.from([1, 2, 3])));
  const uid = newRecordingUid();
  assert.match(uid, UID_RE);
  assert.notEqual(uid, newRecordingUid());
});

/**
 * A fake study server for the participant recording API (the contract), as a fetch function.
 * `faults`: a function (method, path, attempt) -> 'network' | status | undefined, to inject failures.
 */
function fakeServer({ consentText = 'Record me', quota = Infinity, faults = () => undefined } = {}) {
  const recs = new Map();
  const log = [];
  const res = (status, body, headers = {}) => new Response(body === undefined ? null : JSON.stringify(body), { status, headers: { 'Content-Type': 'application/json', ...headers } });
  let used = 0;
  const fetch = async (url, init = {}) => {
    const method = init.method ?? 'GET';
    const path = new URL(url, 'http://x').pathname;
    log.push(`${method} ${path}`);
    const fault = faults(method, path, log.length);
    if (fault === 'network') throw new TypeError('Failed to fetch');
    if (typeof fault === 'number') return res(fault, { detail: `injected ${fault}` });
    if (init.headers?.Authorization !== 'Bearer wet_s_test') return res(401, { detail: 'bad token' });
    const m = /^\/api\/participant\/session\/recordings(?:\/([^/]+)(?:\/(chunks)\/(\d+)|\/(complete))?)?$/.exec(path);
    if (!m) return res(404, { detail: 'no route' });
    const [, uid, chunks, index, complete] = m;
    const state = (r) => ({ uid: r.uid, chunks: [...r.chunks.keys()].sort((a, b) => a - b), bytes: [...r.chunks.values()].reduce((a, c) => a + c.length, 0), complete: r.complete });
    if (method === 'POST' && !uid) {
      const body = JSON.parse(init.body);
      if (!body.consent?.accepted || body.consent.text_sha256 !== hex(Buffer.from(consentText))) return res(403, { detail: 'consent' });
      if (recs.has(body.uid)) return res(200, state(recs.get(body.uid)));
      recs.set(body.uid, { uid: body.uid, meta: body, chunks: new Map(), complete: false, timeline: null });
      return res(201, state(recs.get(body.uid)));
    }
    const r = recs.get(uid);
    if (!r) return res(404, { detail: 'no such recording' });
    if (method === 'GET' && !chunks && !complete) return res(200, state(r));
    if (method === 'PUT' && chunks) {
      const bytes = Buffer.from(await new Response(init.body).arrayBuffer());
      if (init.headers['X-Content-Sha256'] !== hex(bytes)) return res(400, { detail: 'hash mismatch' });
      if (r.complete) return res(409, { detail: 'complete' });
      const old = r.chunks.get(Number(index));
      if (old) return old.equals(bytes) ? res(200, { uid, index: Number(index), duplicate: true }) : res(409, { detail: 'other bytes' });
      if (used + bytes.length > quota) return res(507, { detail: `the study's recordings have reached their limit of ${quota} bytes` });
      used += bytes.length;
      r.chunks.set(Number(index), bytes);
      return res(201, { uid, index: Number(index), duplicate: false });
    }
    if (method === 'POST' && complete) {
      const body = JSON.parse(init.body);
      const missing = [...Array(body.chunk_count).keys()].filter((k) => !r.chunks.has(k));
      if (missing.length) return res(409, { detail: { missing } });
      const all = Buffer.concat([...Array(body.chunk_count).keys()].map((k) => r.chunks.get(k)));
      if (hex(all) !== body.sha256) return res(409, { detail: 'sha256 differs' });
      r.complete = true;
      r.timeline = body.timeline;
      return res(200, { uid, complete: true, bytes: all.length, frames: body.timeline.frames.length });
    }
    return res(405, { detail: 'method' });
  };
  return { fetch, recs, log, bytesOf: (uid) => Buffer.concat([...recs.get(uid).chunks.entries()].sort((a, b) => a[0] - b[0]).map(([, c]) => c)) };
}

const CONSENT = async (text = 'Record me') => ({ text_sha256: await sha256Text(text), accepted: true, accepted_at_ms: 1.7e12 });
const CREATE = async () => ({ consent: await CONSENT(), mime_type: 'video/webm;codecs=vp8', screen: { width_cm: 34, height_cm: 19, width_px: 1280, height_px: 720, camera_offset_cm: [0, -1] }, device: {} });
const chunkBytes = (k, n = 3000) => Uint8Array.from({ length: n + k }, (_, j) => (j * 31 + k * 7) & 0xff);
const TIMELINE = { frames: [{ i: 0, media_time_ms: 0, task: 'grid', target: [0, 0], instruction: null, prediction: null }], events: [] };

test('upload: every chunk is stored before it is sent; network errors and 5xx are retried; the server ends byte-identical', async () => {
  let failures = 0;
  const srv = fakeServer({
    faults: (method, path) => {
      if (method === 'PUT' && /chunks\/[12]$/.test(path) && failures < 6) { failures += 1; return failures % 2 ? 'network' : 503; }
      return undefined;
    },
  });
  const store = new MemoryRecordingStore();
  const seenBeforeSend = [];
  const api = recordingApi('http://x', 'wet_s_test', async (url, init) => {
    if (init.method === 'PUT') {
      const index = Number(url.split('/').pop());
      seenBeforeSend.push(Boolean(await store.getChunk('rec-unit-1', index)));
    }
    return srv.fetch(url, init);
  });
  const states = [];
  const up = await RecordingUpload.create({ store, api, meta: { uid: 'rec-unit-1', token: 'wet_s_test', apiBase: 'http://x', create: await CREATE() }, baseMs: 1, onState: (s) => states.push(s.phase) });
  assert.equal((await store.getMeta('rec-unit-1')).state, 'recording', 'the meta is stored before anything is sent');
  up.start();
  const parts = [0, 1, 2, 3].map((k) => chunkBytes(k));
  for (const p of parts) await up.addChunk(p, { frames: [], events: [] });
  const done = await up.finish(TIMELINE);
  assert.deepEqual(done, { uid: 'rec-unit-1', complete: true, bytes: parts.reduce((a, p) => a + p.length, 0), frames: 1 });
  assert.ok(seenBeforeSend.length >= 4 + 6 && seenBeforeSend.every(Boolean), JSON.stringify(seenBeforeSend));
  assert.equal(up.stats.retries, 6);
  assert.ok(states.includes('retrying') && states.at(-1) === 'complete');
  assert.ok(srv.bytesOf('rec-unit-1').equals(Buffer.from(concatBytes(parts))));
  assert.deepEqual(srv.recs.get('rec-unit-1').timeline, TIMELINE);
  assert.equal(await store.getMeta('rec-unit-1'), null, 'the stored copy is deleted once the server has it all');
  assert.deepEqual(await store.listChunks('rec-unit-1'), []);
  // chunk PUTs in index order: 0, then 1 until it got through, ...
  const order = srv.log.filter((l) => l.startsWith('PUT')).map((l) => Number(l.split('/').pop()));
  assert.deepEqual(order, [...order].sort((a, b) => a - b));
});

test('upload: a reload mid-upload resumes from the store and sends only what the server lacks', async () => {
  let down = false;
  const srv = fakeServer({ faults: (method) => (down && method === 'PUT' ? 'network' : undefined) });
  const store = new MemoryRecordingStore();
  const create = await CREATE();
  const first = await RecordingUpload.create({ store, api: recordingApi('', 'wet_s_test', srv.fetch), meta: { uid: 'rec-unit-2', token: 'wet_s_test', apiBase: '', create }, baseMs: 1 });
  first.start();
  const parts = [0, 1, 2, 3, 4].map((k) => chunkBytes(k));
  await first.addChunk(parts[0]);
  await first.addChunk(parts[1]);
  while (first.stats.sent < 2) await new Promise((r) => setTimeout(r, 2));
  down = true; // the network drops...
  await first.addChunk(parts[2], { frames: [{ i: 0, media_time_ms: 0, task: 'grid', target: [0, 0], instruction: null, prediction: null }], events: [] });
  await new Promise((r) => setTimeout(r, 20));
  await first.stop(); // ... and the tab is reloaded: the page (and this uploader) is gone
  assert.deepEqual(srv.recs.get('rec-unit-2').chunks.size, 2);
  down = false;
  const putsBefore = srv.log.filter((l) => l.startsWith('PUT') && !l.endsWith('/2')).length;
  // the reloaded page: the interrupted recording is finished from what was stored
  const uploads = await resumeStoredRecordings({ store, fetchImpl: srv.fetch });
  assert.equal(uploads.length, 1);
  const done = await uploads[0].done();
  assert.equal(done.complete, true);
  assert.ok(srv.bytesOf('rec-unit-2').equals(Buffer.from(concatBytes(parts.slice(0, 3)))));
  const putsAfter = srv.log.filter((l) => l.startsWith('PUT') && !l.endsWith('/2')).length;
  assert.equal(putsAfter, putsBefore, 'chunks 0 and 1 are not sent again');
  const tl = srv.recs.get('rec-unit-2').timeline;
  assert.equal(tl.frames.length, 1);
  assert.equal(tl.events.at(-1).kind, 'interrupted');
  assert.deepEqual(await store.listMeta(), []);
  // the same recording again (create is idempotent; complete too)
  const again = await recordingApi('', 'wet_s_test', srv.fetch).create({ uid: 'rec-unit-2', ...create });
  assert.deepEqual([again.status, again.body.complete, again.body.chunks], [200, true, [0, 1, 2]]);
});

test('upload: chunks the server lost are sent again when complete lists them missing', async () => {
  const srv = fakeServer();
  const store = new MemoryRecordingStore();
  const up = await RecordingUpload.create({ store, api: recordingApi('', 'wet_s_test', srv.fetch), meta: { uid: 'rec-unit-3', token: 'wet_s_test', create: await CREATE() }, baseMs: 1 });
  up.start();
  for (const k of [0, 1, 2]) await up.addChunk(chunkBytes(k));
  while (up.stats.sent < 3) await new Promise((r) => setTimeout(r, 2));
  srv.recs.get('rec-unit-3').chunks.delete(1); // e.g. a server crash before that chunk reached the disk
  const done = await up.finish(TIMELINE);
  assert.equal(done.complete, true);
  assert.ok(srv.bytesOf('rec-unit-3').equals(Buffer.from(concatBytes([0, 1, 2].map((k) => chunkBytes(k))))));
  assert.ok(srv.log.includes('GET /api/participant/session/recordings/rec-unit-3'));
});

test('upload: a full study storage (507) and a refused consent stop the upload with a clear reason; nothing stored is lost', async () => {
  const srv = fakeServer({ quota: 5000 });
  const store = new MemoryRecordingStore();
  const up = await RecordingUpload.create({ store, api: recordingApi('', 'wet_s_test', srv.fetch), meta: { uid: 'rec-unit-4', token: 'wet_s_test', create: await CREATE() }, baseMs: 1 });
  up.start();
  for (const k of [0, 1]) await up.addChunk(chunkBytes(k));
  up.finish(TIMELINE).catch(() => {});
  await assert.rejects(up.done(), (err) => err instanceof UploadRefused && err.status === 507 && /storage for recordings is full: .*limit of 5000 bytes/.test(err.message));
  assert.equal((await store.listChunks('rec-unit-4')).length, 2, 'both chunks still stored');
  assert.equal(up.stats.phase, 'refused');

  const other = await CREATE();
  other.consent = await CONSENT('another text');
  const up2 = await RecordingUpload.create({ store, api: recordingApi('', 'wet_s_test', srv.fetch), meta: { uid: 'rec-unit-5', token: 'wet_s_test', create: other }, baseMs: 1 });
  up2.start();
  await assert.rejects(up2.done(), (err) => err.status === 403 && /the recording refused \(HTTP 403\)/.test(err.message));
  await assert.rejects(RecordingUpload.create({ store, api: null, meta: { uid: 'bad uid!', create: {} } }), /8-64 chars/);
  assert.throws(() => { up.meta.state = 'stopped'; up.addChunk(new Uint8Array(1)); }, /no more chunks/);
});

test('timelineFromParts: the stored rows in order, marked interrupted', () => {
  const f = (i, t) => ({ i, media_time_ms: t, task: null, target: null, instruction: null, prediction: null });
  const tl = timelineFromParts([{ frames: [f(0, 0), f(1, 33)], events: [{ t_ms: 0, kind: 'recorder_start', label: '' }] }, { frames: [f(3, 100)], events: [] }]);
  assert.deepEqual(tl.frames.map((x) => x.i), [0, 1, 3]);
  assert.deepEqual(tl.events.map((e) => e.kind), ['recorder_start', 'interrupted']);
  assert.equal(tl.events[1].t_ms, 100);
});
