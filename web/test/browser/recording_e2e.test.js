// Issue #16 end to end: a synthetic session (`webeyetrack synth session`, 15 fps) with each frame's
// index stamped into its pixels (frame_code.js) is played as Chromium's fake webcam through the
// participant page's recording task (tracker with the test-fixture model, all three tasks at a
// fast pace) -> the chunked upload, with the browser OFFLINE for a few seconds in the middle ->
// the researcher's dataset export -> `webeyetrack convert-dataset webeyetrack-recordings` ->
// `webeyetrack train` (tiny, toy subjects) + `webeyetrack eval` with the recorded participant held out.
//
// Ground truth, independent of the page's own timeline: an init script (1) reads the frame code of
// every frame the recording task's video presents, with the frame's requestVideoFrameCallback
// times, and (2) logs every change of the dot element (MutationObserver, on the animation frame's
// clock, document.timeline.currentTime). The dot shown when frame k was captured is the DOM's dot
// at frame k's capture time (captureTime when plausible, else the callback time: then by callback
// order, and a change drawn at the callback's own time is on the screen after it, so that frame
// saw the previous dot, whichever callback of the rendering step ran first). The exported
// video is decoded with OpenCV; each decoded frame's code says which camera frame it is, and its
// target in frames.csv, and in the converted shards, must equal that truth EXACTLY (1e-6, the CSV's
// rounding). Frames the display never presented have no row (counted; their codes are checked to
// be absent from the presented ones). Not checked, counted and bounded: frames captured within
// CHANGE_WINDOW_MS of a dot change (either dot is right), and a clip frame the busy fake camera
// delivered twice (two camera frames with one code).

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { createHash } from 'node:crypto';
import { existsSync, mkdirSync, openSync, readSync, closeSync, rmSync, statSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { FRAME_CODE, codeReaderSource, stampFrameCodes } from './frame_code.js';
import { REPO_ROOT, launchBrowser, routeTestModel, startServer, tempDir } from './harness.js';
import { api, createResearcher, driveParticipant, installMediaSpy } from './recording_flow.js';

const PY = path.join(REPO_ROOT, '.venv', 'bin', 'python');
const FPS = 15;
const CLIP_S = 32; // longer than the recording: every frame code in it is unique
const PACE = 0.35; // the schedule at 35 % of its duration (~18 s)
const OFFLINE_AT_MS = 4000, OFFLINE_MS = 4000; // after the recorder started
// A frame captured this close to a dot change (the page's and the probe's animation-frame clocks
// may differ by their timer rounding) is not checked: either dot is right (counted, bounded).
const CHANGE_WINDOW_MS = 0.2;
const CONSENT = 'I agree that a video of my face is recorded while I follow dots, and sent to the researchers of this study.';
const SCRIPT = {
  seed: 16, subject: 'grace_hopper-v173', fps: FPS, width: 640, height: 480, hfov_deg: 60,
  screen: { width_cm: 34, height_cm: 19, camera_offset_cm: 1 },
  phases: [{ type: 'free', duration_ms: CLIP_S * 1000, fixation_ms: [300, 900], drift_cm: 2, lean_cm: 5, yaw_deg: 8, pitch_deg: 5 }],
};

let server, browser, researcher, work, clip, clipFrames;

/** Frames in a Y4M (fixed-size frames: the header line, then 'FRAME\n' + w*h*3/2 bytes each). */
function y4mFrames(file) {
  const fd = openSync(file, 'r');
  const head = Buffer.alloc(256);
  readSync(fd, head, 0, 256, 0);
  closeSync(fd);
  const line = head.subarray(0, head.indexOf(0x0a)).toString('latin1');
  const w = Number(/ W(\d+)/.exec(line)[1]), h = Number(/ H(\d+)/.exec(line)[1]);
  return (statSync(file).size - line.length - 1) / (6 + (w * h * 3) / 2);
}

before(async () => {
  await build();
  // the rendered, stamped clip is cached in build/ (the script's hash names it)
  const name = createHash('sha256').update(JSON.stringify(SCRIPT)).digest('hex').slice(0, 12);
  const dir = path.join(REPO_ROOT, 'build', 'test', 'recording_e2e', name);
  clip = path.join(dir, 'coded.y4m');
  if (!existsSync(clip)) {
    mkdirSync(dir, { recursive: true });
    writeFileSync(path.join(dir, 'script.yaml'), JSON.stringify(SCRIPT));
    execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'), ['synth', 'session', '--script', path.join(dir, 'script.yaml'), '--out', path.join(dir, 'session'), '--no-webm'],
      { stdio: ['ignore', 'ignore', 'inherit'], env: { ...process.env, TQDM_DISABLE: '1', TF_CPP_MIN_LOG_LEVEL: '3' } });
    stampFrameCodes(path.join(dir, 'session', 'session.y4m'), `${clip}.tmp`);
    execFileSync('mv', [`${clip}.tmp`, clip]);
    rmSync(path.join(dir, 'session', 'session.y4m'));
  }
  clipFrames = y4mFrames(clip);
  work = tempDir('webeyetrack-recording-e2e-');
  server = await startServer();
  researcher = createResearcher(server);
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (work) rmSync(work, { recursive: true, force: true });
});

/** Init script: the recording video's frame codes and the dot element's changes (see the header). */
function installTruthProbes({ readerSource, bits, block }) {
  new Function(readerSource)();
  const truth = { frames: [], dots: [] };
  let seq = 0; // one order for both logs: a frame callback and a dot change of one rendering step share a time
  window.__truth = truth;
  let ctx = null;
  const orig = HTMLVideoElement.prototype.requestVideoFrameCallback;
  HTMLVideoElement.prototype.requestVideoFrameCallback = function (cb) {
    if (this.dataset.role !== 'recording') return orig.call(this, cb);
    const v = this;
    return orig.call(this, (now, md) => {
      if (!ctx) ctx = new OffscreenCanvas(v.videoWidth, v.videoHeight).getContext('2d', { willReadFrequently: true });
      ctx.drawImage(v, 0, 0);
      const last = truth.frames[truth.frames.length - 1];
      if (!last || last.mt !== md.mediaTime) {
        truth.frames.push({ seq: seq++, k: window.__readCode(ctx, v.videoWidth, v.videoHeight, bits, block), mt: md.mediaTime, now, ct: md.captureTime ?? null });
      }
      cb(now, md);
    });
  };
  const watch = () => {
    const dot = document.getElementById('target');
    if (!dot) return void requestAnimationFrame(watch);
    const log = () => {
      const visible = dot.classList.contains('visible');
      const pct = (s) => Number(String(s).replace('%', '')) / 100 - 0.5;
      const target = visible ? [pct(dot.style.left), pct(dot.style.top)] : null;
      const prev = truth.dots[truth.dots.length - 1];
      if (prev && JSON.stringify(prev.target) === JSON.stringify(target)) return;
      truth.dots.push({ seq: seq++, t: document.timeline.currentTime, wall: performance.now(), target });
    };
    log();
    new MutationObserver(log).observe(dot, { attributes: true, attributeFilter: ['style', 'class'] });
  };
  document.addEventListener('DOMContentLoaded', watch);
}

/** Unzip the export, decode video.webm with OpenCV (time, frame code), read the converter's shards. */
const INSPECT_PY = String.raw`
import csv, io, json, sys, zipfile
import cv2, numpy as np
zpath, shards, bits, block = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
z = zipfile.ZipFile(zpath)
ds = json.loads(z.read("dataset.json"))
(p,) = ds["participants"]
sub = p["participant"]
video = z.read(f"{sub}/video.webm")
open(sys.argv[5], "wb").write(video)
cap = cv2.VideoCapture(sys.argv[5])
decoded = []
while True:
    ok, f = cap.read()
    if not ok:
        break
    t = cap.get(cv2.CAP_PROP_POS_MSEC)
    g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)
    h, w = g.shape
    k = 0
    for b in range(bits):
        blk = g[h - block + 2:h - 2, w - bits * block + b * block + 2:w - bits * block + (b + 1) * block - 2]
        if blk.mean() > 128:
            k |= 1 << b
    decoded.append([t, k])
rows = list(csv.DictReader(io.StringIO(z.read(f"{sub}/frames.csv").decode())))
from webeyetrack.training.blazegaze.data import ShardDataset
fr = ShardDataset([shards]).frames
out = {
    "dataset": ds, "participant": sub, "decoded": decoded, "rows": rows,
    "screen": json.loads(z.read(f"{sub}/screen.json")), "device": json.loads(z.read(f"{sub}/device.json")),
    "consent": json.loads(z.read(f"{sub}/consent.json")), "video_sha256": __import__("hashlib").sha256(video).hexdigest(),
    "shards": [[int(i), float(t[0]), float(t[1]), s] for i, t, s in zip(fr["frame_id"], fr["target_norm"], fr["subject"])],
    "files": sorted(z.namelist()),
    "events": list(csv.DictReader(io.StringIO(z.read(f"{sub}/events.csv").decode()))) if f"{sub}/events.csv" in z.namelist() else [],
}
print(json.dumps(out))
`;

/** Train a tiny model on toy subjects + the converted recording, then eval with the recording held out. */
const EVAL_PY = String.raw`
import json, sys
from pathlib import Path
sys.path.insert(0, sys.argv[3])
import numpy as np
from tests.blazegaze.toy_shards import make_arrays
from webeyetrack.cli import main
from webeyetrack.training.blazegaze.data import ShardDataset, write_shard_dir
shards, run = Path(sys.argv[1]), Path(sys.argv[2])
f = ShardDataset([shards]).frames
toy = make_arrays()
ef = toy["eye_features"]
toy["eye_features"] = np.concatenate([ef, np.zeros((len(ef), f["eye_features"].shape[1] - ef.shape[1]), np.float32)], axis=1)
toy_dir = write_shard_dir(run / "toy", toy, shard_size=64, generator={"name": "toy"})
subjects = sorted(set(f["subject"].tolist()))
tiny = Path(sys.argv[3]) / "training" / "configs" / "tiny.yaml"
sets = ["--set", f"data.dirs=[{toy_dir}, {shards}]", "--set", f"out_dir={run / 'run'}",
        "--set", f"data.holdout_identities=[{', '.join(subjects)}]", "--set", "maml.inner_lr_sweep=[]"]
assert main(["train", "--config", str(tiny), *sets]) == 0
assert main(["eval", "--config", str(tiny), *sets]) == 0
print(json.dumps({"subjects": subjects, "results": json.loads((run / "run" / "eval" / "results.json").read_text())}))
`;

/**
 * The dot on the screen when the probed frame `f` was captured (null: none). With a plausible
 * captureTime: the last dot drawn before it. Without (the callback time stands in): the last dot
 * changed before the frame's callback ran, by the probes' common order.
 * @returns {{target: [number, number]|null, byTime: boolean}}
 */
function dotFor(dots, f) {
  const byTime = Number.isFinite(f.ct) && f.ct <= f.now && f.ct >= f.now - 1000;
  let cur = null;
  for (const d of dots) {
    // by callback order, except a change drawn at the callback's own time (the same rendering step):
    // it is on the screen after that time, so the frame saw the previous dot (docs/study/recording.md),
    // whichever of the two callbacks the browser happened to run first
    const before = byTime ? d.t < f.ct : d.seq < f.seq && !(Math.abs(d.t - f.now) < CHANGE_WINDOW_MS);
    if (before) cur = d; else break;
  }
  return { target: cur ? cur.target : null, byTime };
}

test('recording task -> upload with a network cut -> export -> convert -> eval; targets match the truth frame for frame', { timeout: 900000 }, async (t) => {
  const study = await api(server, researcher, 'POST', '/api/studies', {
    name: 'Recording end to end', consent_text: 'Consent for the test.', screen: { require_fullscreen: false },
    calibration: { n_calibration_points: 5, n_validation_points: 4, point_duration_ms: 400, max_accuracy_deg: 30 },
    recording: { enabled: true, consent_text: CONSENT, tasks: ['grid', 'pursuit', 'head'] },
  });
  const [link] = await api(server, researcher, 'POST', `/api/studies/${study.id}/links`, { count: 1 });
  const page = await browser.context.newPage();
  await page.setViewportSize({ width: 1280, height: 720 });
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  const chunkPuts = new Map(); // index -> body of the PUT that was answered 2xx
  const failedPuts = [];
  page.on('requestfailed', (r) => { if (r.method() === 'PUT' && r.url().includes('/chunks/')) failedPuts.push(r.url().split('/').pop()); });
  page.on('requestfinished', async (r) => {
    if (r.method() !== 'PUT' || !r.url().includes('/chunks/')) return;
    const res = await r.response();
    if (res && res.status() < 300) chunkPuts.set(Number(r.url().split('/').pop()), r.postDataBuffer());
  });
  await routeTestModel(page);
  await page.addInitScript(installMediaSpy);
  await page.addInitScript(installTruthProbes, { readerSource: codeReaderSource(), ...FRAME_CODE });
  await page.goto(`${server.url}/study/?model=/__test_model__/&rec_pace=${PACE}#${link.token}`);

  // The network cut: OFFLINE_AT_MS after the recorder started, for OFFLINE_MS.
  let offline = null;
  const cut = (async () => {
    await page.waitForFunction(() => window.__media?.starts === 1, null, { timeout: 400000, polling: 100 });
    await page.waitForTimeout(OFFLINE_AT_MS);
    const before = chunkPuts.size;
    await browser.context.setOffline(true);
    await page.waitForTimeout(OFFLINE_MS);
    await browser.context.setOffline(false);
    offline = { chunksBefore: before, failedDuring: failedPuts.length };
  })();
  const { done, steps } = await driveParticipant(page, { recording: 'accept', timeoutMs: 400000 });
  await cut;
  assert.ok(done, `flow did not finish: ${steps.join(' > ')}`);
  const rec = await page.evaluate(() => window.webeyetrackRecording);
  const truth = await page.evaluate(() => window.__truth);
  const media = await page.evaluate(() => window.__media);
  t.diagnostic(`page: ${JSON.stringify(rec)}`);
  t.diagnostic(`network cut: ${OFFLINE_MS} ms from ${OFFLINE_AT_MS} ms after start; chunk PUTs failed: ${failedPuts.length} (indices ${[...new Set(failedPuts)].join(',')}); chunks acknowledged before the cut ${offline.chunksBefore}`);
  assert.equal(media.recorders, 1);
  assert.ok(failedPuts.length >= 1, 'the cut made chunk uploads fail');
  assert.deepEqual(rec.errors, []);
  assert.equal(rec.mimeType, 'video/webm;codecs=vp8');

  // The researcher's side: one complete recording, the export, byte-identical video
  const [listed] = await api(server, researcher, 'GET', `/api/studies/${study.id}/recordings`);
  assert.equal(listed.complete, true);
  assert.equal(listed.bytes, rec.bytes);
  const zipRes = await fetch(`${server.url}/api/studies/${study.id}/export/dataset`, { headers: { Authorization: `Bearer ${researcher}` } });
  assert.equal(zipRes.status, 200);
  const zip = path.join(work, 'dataset.zip');
  writeFileSync(zip, Buffer.from(await zipRes.arrayBuffer()));
  const shards = path.join(work, 'shards');
  const conv = execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'), ['convert-dataset', 'webeyetrack-recordings', zip, '--out', shards],
    { encoding: 'utf8', env: { ...process.env, TQDM_DISABLE: '1', TF_CPP_MIN_LOG_LEVEL: '3' }, stdio: ['ignore', 'pipe', 'pipe'] });
  t.diagnostic(`convert: ${conv.trim().split('\n').slice(-3).join(' | ')}`);
  const x = JSON.parse(execFileSync(PY, ['-c', INSPECT_PY, zip, shards, String(FRAME_CODE.bits), String(FRAME_CODE.block), path.join(work, 'video.webm')],
    { encoding: 'utf8', maxBuffer: 256 * 1024 * 1024, env: { ...process.env, TF_CPP_MIN_LOG_LEVEL: '3' } }).trim().split('\n').pop());
  const sent = Buffer.concat([...chunkPuts.keys()].sort((a, b) => a - b).map((k) => chunkPuts.get(k)));
  assert.equal([...chunkPuts.keys()].length, rec.chunks);
  assert.equal(createHash('sha256').update(sent).digest('hex'), x.video_sha256, 'the exported video is the chunks as the page recorded them');
  t.diagnostic(`page events: ${x.events.filter((e) => !['task_start', 'instruction'].includes(e.kind)).map((e) => `${e.kind}@${e.t_ms}${e.label ? ` (${e.label})` : ''}`).join('; ')}`);
  assert.equal(x.consent.text, CONSENT);
  assert.equal(x.consent.text_sha256, createHash('sha256').update(CONSENT, 'utf8').digest('hex'));
  assert.equal(x.screen.width_px, 1280);
  assert.deepEqual(x.screen.camera_offset_cm, [0, -1]);
  assert.equal(x.device.video_width, 640);

  // Frame identity: decoded frame j has code k_j, increasing (the fake camera plays the clip in real
  // time and loops it: it skips clip frames when the machine is slow, and the codes wrap at the
  // clip's end; both logs are unwrapped in time order, the decoded one from the probe's count)
  const { decoded, rows } = x;
  assert.ok(Number.isInteger(clipFrames) && clipFrames > 300, `clip of ${clipFrames} frames`);
  const N = clipFrames;
  let off = 0;
  truth.frames.forEach((f, n) => { if (n && f.k + off < truth.frames[n - 1].k) off += N; f.k += off; });
  assert.ok(truth.frames.at(-1).k - truth.frames[0].k < N, 'the probe saw less than one loop of the clip');
  const rawToCode = new Map(truth.frames.map((f) => [f.k % N, f.k]));
  const raw = decoded.map((d) => d[1]);
  const js = raw.findIndex((k) => rawToCode.has(k));
  assert.ok(js >= 0, 'a recorded frame was presented');
  const codes = new Array(raw.length);
  codes[js] = rawToCode.get(raw[js]);
  for (let j = js + 1; j < raw.length; j++) { let c = codes[j - 1] - (codes[j - 1] % N) + raw[j]; if (c < codes[j - 1]) c += N; codes[j] = c; }
  for (let j = js - 1; j >= 0; j--) { let c = codes[j + 1] - (codes[j + 1] % N) + raw[j]; if (c > codes[j + 1]) c -= N; codes[j] = c; }
  decoded.forEach((d, j) => { d[1] = codes[j]; });
  for (let j = 1; j < codes.length; j++) assert.ok(codes[j] >= codes[j - 1], `decoded frame ${j}: code ${codes[j]} after ${codes[j - 1]}`);
  // A clip frame the camera delivered twice (it does, now and then, on a busy machine) is two camera
  // frames with one code: such frames cannot be told apart by their pixels and are left out (counted).
  const count = (list) => list.reduce((m, k) => m.set(k, (m.get(k) ?? 0) + 1), new Map());
  const probeCount = count(truth.frames.map((f) => f.k));
  const fileCount = count(codes);
  const repeated = new Set([...probeCount, ...fileCount].filter(([, n]) => n > 1).map(([k]) => k));
  assert.ok(codes.at(-1) - codes[0] < clipFrames, 'the recording spans less than the clip (each code names one frame)');
  // every frame the camera delivered while recording is in the file: the presented frames between
  // the first and the last recorded one are all there
  const inFile = new Set(codes);
  const presentedDuring = truth.frames.filter((f) => f.k >= codes[0] && f.k <= codes.at(-1) && !repeated.has(f.k));
  assert.deepEqual(presentedDuring.filter((f) => !inFile.has(f.k)).map((f) => f.k), [], 'presented while recording, but not in the file');
  const presented = new Map(truth.frames.map((f) => [f.k, f]));
  // Frame 0's media time: presented (the rule), or else from the first presented frame in the file
  const j0 = codes.findIndex((k) => presented.has(k));
  const mt0 = presented.get(codes[j0]).mt - decoded[j0][0] / 1000 - (j0 ? 0.0005 : 0);
  t.diagnostic(`frame 0 of the file: code ${codes[0]}, ${j0 === 0 ? 'presented' : `never presented (the first presented is file frame ${j0})`}; presented before it: ${truth.frames.filter((f) => f.k < codes[0]).length}`);
  const ms3 = (v) => Math.round(Number(v) * 1000) / 1000; // OpenCV's times carry float noise (72.00000000000001)
  // rows by `i`, the frame's index in the file (the camera can deliver two frames within 1 ms when it
  // catches up: equal WebM timestamps, so the time alone does not name a frame)
  const byIndex = new Map(rows.map((r) => [Number(r.i), r]));
  assert.equal(byIndex.size, rows.length, 'one row per frame index');
  let checked = 0, withTarget = 0, noRow = 0, atChange = 0, byCapture = 0, twice = 0, misread = 0;
  const timeMism = [];
  const redelivered = [];
  const gapsMs = decoded.slice(1).map((d, j) => d[0] - decoded[j][0]).sort((a, b) => a - b);
  const ivMs = gapsMs[Math.floor(gapsMs.length / 2)];
  const mism = [];
  for (const [j, [tMs, k]] of decoded.entries()) {
    if (repeated.has(k)) { twice += 1; continue; }
    const f = presented.get(k);
    const row = byIndex.get(j);
    if (!f) {
      // On a busy machine the probe's drawImage can grab the video's next frame instead of the one
      // whose callback is running: then the probe logs another code at this frame's media time. A row
      // on such a frame is the page's (right) answer that the probe cannot check: counted, bounded below.
      const atSameTime = row && truth.frames.find((p) => Math.abs((p.mt - mt0) * 1000 - ms3(tMs)) < 1 && p.k !== k);
      if (atSameTime) { misread += 1; continue; }
      noRow += 1;
      assert.equal(row, undefined, `frame ${j} (code ${k}) was never presented, yet has a row`);
      continue;
    }
    assert.ok(row, `decoded frame ${j} (code ${k}, ${tMs} ms) was presented but has no row`);
    assert.equal(ms3(row.media_time_ms), ms3(tMs), `row ${j}: media_time_ms ${row.media_time_ms}, the decoded frame's ${tMs}`);
    // the WebM timestamp is the frame's media time from frame 0, truncated to ms
    const expectMs = (f.mt - mt0) * 1000;
    if (Math.abs(ms3(tMs) - expectMs) > ivMs / 2) {
      // another delivery of the same clip frame (the presented one came a frame or more later): counted
      twice += 1;
      redelivered.push({ j, code: k, webm: ms3(tMs), presentedAt: Math.round(expectMs) });
      continue;
    }
    if (j0 === 0 ? ms3(tMs) !== Math.floor(expectMs + 1e-6) : Math.abs(ms3(tMs) - expectMs) >= 1) {
      timeMism.push({ j, code: k, webm: ms3(tMs), media: Math.round(expectMs * 1000) / 1000, prev: decoded[j - 1]?.slice(), row: row ? row.media_time_ms : null });
    }
    const { target: want, byTime } = dotFor(truth.dots, f);
    // by capture time, a dot change within CHANGE_WINDOW_MS of it: either answer is right (counted)
    if (byTime && truth.dots.some((d) => Math.abs(d.t - f.ct) < CHANGE_WINDOW_MS)) { atChange += 1; continue; }
    if (byTime) byCapture += 1;
    const got = row.target_x === '' ? null : [Number(row.target_x), Number(row.target_y)];
    const same = (want === null && got === null) || (want && got && Math.abs(want[0] - got[0]) < 1e-6 && Math.abs(want[1] - got[1]) < 1e-6);
    if (!same) {
      // what the reference rested on, for the message: the lookup, the capture time against the
      // callback, and the nearest dot change by either clock
      const near = (x, key) => Math.min(...truth.dots.map((d) => Math.abs(d[key] - x)));
      const hasCt = Number.isFinite(f.ct);
      mism.push({ j, k, want, got, byTime, ctMinusNowMs: hasCt ? Math.round((f.ct - f.now) * 10) / 10 : null,
        changeFromCaptureMs: hasCt ? Math.round(near(f.ct, 't') * 10) / 10 : null, seqFromChange: near(f.seq, 'seq') });
    }
    checked += 1;
    if (want) withTarget += 1;
  }
  const gaps = codes.slice(1).filter((c, j) => c !== codes[j] + 1).length;
  t.diagnostic(`camera: ${decoded.length} frames in ${((decoded.at(-1)[0] - decoded[0][0]) / 1000).toFixed(1)} s of video (${gaps} gaps in the clip's frame codes: frames the fake camera skipped)`);
  t.diagnostic(`decoded ${decoded.length} frames (codes ${codes[0]}..${codes.at(-1)}): ${checked} checked exactly (${withTarget} with a dot), ${noRow} never presented (no row), ${misread} presented but read as another code by the probe, ${atChange} excluded at a dot change, ${twice} left out (a clip frame the camera delivered twice); ${byCapture} looked up by captureTime, the rest by callback order; rows ${rows.length}; rows with a prediction ${rows.filter((r) => r.pred_state).length}`);
  t.diagnostic(`WebM timestamp != the presented frame's media time from frame 0 (truncated): ${JSON.stringify(timeMism)}; clip frames delivered twice (pixels of another delivery): ${JSON.stringify(redelivered)}`);
  assert.deepEqual(timeMism, [], 'every WebM timestamp is the media time of its frame, from frame 0, truncated to ms');
  assert.deepEqual(mism.slice(0, 5), [], `${mism.length} frames with another target than the one shown`);
  assert.ok(withTarget >= 0.5 * decoded.length, `${withTarget} frames with a dot of ${decoded.length}`);
  // the pursuit dot moves every display frame (16.7 ms), so ~2.4 % of its frames fall in the window by chance
  assert.ok(atChange <= Math.max(2, 0.05 * decoded.length), `${atChange} frames within ${CHANGE_WINDOW_MS} ms of a dot change by capture time`);
  assert.ok(noRow <= 0.1 * decoded.length, `${noRow} frames never presented`);
  assert.ok(misread <= Math.max(2, 0.05 * decoded.length), `${misread} frames the probe read as another code`);
  assert.ok(twice <= 2, `${twice} frames of clip frames delivered twice`);
  // all three tasks and the head instructions are in the rows
  assert.deepEqual([...new Set(rows.map((r) => r.task).filter(Boolean))], ['grid', 'pursuit', 'head']);
  assert.deepEqual([...new Set(rows.map((r) => r.instruction).filter(Boolean))], ['lean_in', 'lean_back', 'move_left', 'move_right']);
  assert.ok(rows.filter((r) => r.pred_state).length > 0, 'the tracker\'s predictions are in the rows');

  // The converter's shards: each frame_id is the decoded frame's index; its target is the truth
  const codeOf = new Map(decoded.map(([, k], j) => [j, k]));
  let shardChecked = 0;
  for (const [fid, tx, ty] of x.shards) {
    if (repeated.has(codeOf.get(fid))) continue;
    const f = presented.get(codeOf.get(fid));
    const { target: want, byTime } = dotFor(truth.dots, f);
    if (byTime && truth.dots.some((d) => Math.abs(d.t - f.ct) < CHANGE_WINDOW_MS)) continue;
    assert.ok(want && Math.abs(want[0] - tx) < 1e-5 && Math.abs(want[1] - ty) < 1e-5, `shard frame ${fid}: ${tx},${ty} vs ${JSON.stringify(want)}`);
    shardChecked += 1;
  }
  t.diagnostic(`shards: ${x.shards.length} frames (the face found and a dot shown), ${shardChecked} checked against the truth`);
  assert.ok(x.shards.length >= 0.5 * withTarget, `${x.shards.length} shard frames of ${withTarget} with a dot`);

  // eval runs on it (tiny model trained on toy subjects + this recording, the recording held out)
  const ev = JSON.parse(execFileSync(PY, ['-c', EVAL_PY, shards, path.join(work, 'eval'), REPO_ROOT],
    { encoding: 'utf8', cwd: REPO_ROOT, maxBuffer: 64 * 1024 * 1024, env: { ...process.env, TQDM_DISABLE: '1', TF_CPP_MIN_LOG_LEVEL: '3' }, stdio: ['ignore', 'pipe', 'pipe'] }).trim().split('\n').pop());
  t.diagnostic(`eval subjects ${ev.subjects.join(', ')}; mean cm at k=0: ${JSON.stringify(Object.fromEntries(Object.entries(ev.results.mean).map(([m, v]) => [m, v['0']?.cm])))}`);
  assert.deepEqual(ev.results.subjects.sort(), ev.subjects);
  assert.ok(Number.isFinite(ev.results.mean.blazegaze['0'].cm));
  assert.deepEqual(errors, []);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});
