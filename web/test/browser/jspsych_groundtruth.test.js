// The jsPsych example (/examples/jspsych/) against a synthetic session's ground truth (issue #14:
// "the trial data has gaze samples whose on-screen positions match the session's ground truth
// within the tracker's own accuracy").
//
// A synthetic session (`webeyetrack synth session`, training/synth) plays IN REAL TIME as Chromium's
// fake webcam while the example runs its own timeline: camera + face guide -> calibration (5 dots)
// -> validation (5 dots) -> the reading page and the free-viewing image, recorded by the
// `webeyetrack` extension. The synthetic eyes look where the page shows its dots during calibration
// and validation, and at known screen points during the two recorded trials (3 fixations while
// reading, 4 on the image). Then, on the trial data itself (viewport px, as the extension records
// them; each sample traced to its source frame, below):
//   - per known fixation (>= MIN_FIX_SAMPLES ok samples), the mean offset of its samples from the
//     true gaze (cm on the screen, the validation's definition of accuracy) is at most the
//     validation's worst dot + MARGIN_CM;
//   - over all the fixations' samples, at most the validation's accuracy + POOLED_MARGIN_CM;
//   - the fixations separate: each one's mean gaze is nearer its own point than any other point of
//     its trial (a constant answer, a still face, a flipped axis fail), and a constant answer at
//     each trial's mean gaze would break the per-fixation bound (the bound has power).
// The validation's figures are the plugin's own (its trial data); the test recomputes them from the
// samples and dot windows it saw (validationMetrics) and requires the same accuracy, which also
// gives each dot's accuracy and shows that samples, frames and windows line up.
//
// SYNCHRONISATION. The fake camera loops the clip from when the camera opens; the page runs on its
// own timers. Every frame of the clip carries its index as a 16-bit code (frame_code.js, shared with
// benchmarks/realtime_session.mjs), read in the page on every frame. CLOCK: Chromium stamps each
// frame with the time it delivered it, and on this shared machine it delivers the clip unevenly
// (13-15 frames/s over 2 s spans, stalls of 250-340 ms; measured), so a page timed by those
// stamps drifted by up to 20 frames against the clip within the validation and the test failed
// out of step. So the page's video frames carry their time in the clip instead (clipClockSource:
// requestVideoFrameCallback's mediaTime = frame code / fps, as a real camera stamps capture times);
// the page's own timers stay on the wall clock. Each gaze sample's t is then its frame's time in
// the clip, which gives it its ground truth.
// The clip opens with a long look at the centre. A probe clicks the camera page's Continue on clip
// frame LEAD_MS (on a later pass of the loop if the guide was not 'good' by then) and the reading
// page's Done when the reading fixations are over. After Continue the page keeps to whole frames:
// the calibrate plugin waits instructions_ms, then each dot lasts from one sample to the first
// sample at least dot_ms later (30 frames at 1950 ms and 15 frames/s, one more per frame dropped at
// its end, or more if the wall clock's dot_ms outlasts them). The clip's dots start a few frames
// after the page's and last one frame longer, because the page can only fall behind (dropped
// frames, a slow personalisation before the validation). settleMs 1200 (the example's query
// parameter) gives each dot 12 frames (800 ms) of slack. The test does not take the plan on trust:
// the probe records each dot's first sample, and every calibration and validation window must have
// the synthetic eyes on its dot in >= MIN_IN_STEP of its frames, else the test fails ("out of
// step") before it judges the tracker (it does with the clip's calibration 1 s early).
// recalibrations=0: a recalibration would leave the plan.
//
// GEOMETRY. The tracker's screen is the example's default 34 x 19 cm (screenCm), the viewport
// 1280 x 720 CSS px (= window.screen here; 37.6 px/cm across, 37.9 down), the camera 1 cm above the
// screen with a 60 deg field of view (the tracker's defaults). The synthetic session uses the same
// screen, camera offset and field of view, and the test asserts that the tracker was told them.
//
// Measured (docs/jspsych/README.md; the 2-core machine shared with other runs, load 7-10; 15
// frames/s; grace_hopper-v173, a face no training set renders), 4 runs: every dot window in step
// (1.00); validation 2.18-2.94 cm (1.90-2.58 deg), its dots 0.78-3.67 cm; trial fixations
// 1.93-2.31 cm pooled, 0.8-4.6 cm per fixation, the worst always the lower-centre reading point
// (the tracker puts downward gaze up to 170 px too high, as on the validation's lower dots). About
// 55-60 s with the clip cached in build/test-sessions/, 70-100 s when it renders the clip.
//
// WEBEYETRACK_SCREENSHOTS=DIR saves jspsych_groundtruth.png there: the free-viewing trial's samples
// over the image, coloured by fixation, with the true points and the validation accuracy's radius.

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { Screen } from '../../src/geometry/screen.js';
import { targetGrid, validationMetrics } from '../../src/tracker/metrics.js';
import { clipClockSource, stampFrameCodes } from './frame_code.js';
import { REPO_ROOT, launchBrowser, startServer } from './harness.js';
import { readSession } from './session_compare.js';

const FPS = 15;
const FRAME_MS = 1000 / FPS;
const VIEW = { width: 1280, height: 720 };
const SCREEN = { widthCm: 34, heightCm: 19, cameraOffsetCm: 1, hfovDeg: 60 };
/** The example's query parameters. recalibrations=0: a recalibration would leave the clip's plan. */
const PAGE = { points: 5, dotMs: 1950, settleMs: 1200, imageMs: 6000, recalibrations: 0, thresholdDeg: 5 };
const CAL_TARGETS = targetGrid(PAGE.points, 0.1); // the calibrate plugin's dots (margin 0.1), in its order
const VAL_TARGETS = targetGrid(5, 0.15); // the validate plugin's (margin 0.15)
/** Known fixations (normalised screen points): on the reading text, then on the image. */
const READING_POINTS = [[-0.25, -0.3], [0.25, -0.3], [0, 0.25]];
const READING_FIX_MS = 2000;
const IMAGE_POINTS = [[-0.28, -0.28], [0.28, -0.28], [0.28, 0.28], [-0.28, 0.28]];
const IMAGE_FIX_MS = 1500;
const LEAD_MS = 8000; // the clip's frame at which Continue is pressed
const INSTRUCTIONS_MS = 1500; // the calibrate plugin's instructions_ms (its default)
/**
 * The page's dots in clip frames (on the clip clock): a dot lasts from its first sample to the
 * first sample at least dot_ms later, 30 frames at 1950 ms and 15 frames/s (more when frames are
 * dropped at its end or the wall clock's dot_ms outlasts them, never fewer). The first calibration
 * dot appears with the sample of the frame on screen instructions_ms (wall clock) after Continue:
 * 22 frames; the first validation dot with the last calibration dot's end sample (personalising and
 * saving take less than a frame on the idle machine): 0 frames.
 */
const DOT_FRAMES = Math.ceil(PAGE.dotMs / FRAME_MS - 1e-6) + (Number.isInteger(PAGE.dotMs / FRAME_MS) ? 1 : 0);
const CAL_AFTER_CONTINUE_FRAMES = Math.floor(INSTRUCTIONS_MS / FRAME_MS);
const VAL_AFTER_CAL_FRAMES = 0;
/**
 * The clip's dots last as long as the page's and start LAG frames after them (on the idle
 * machine). A window (settle .. end) has the eyes on its dot while the clip's dot starts between 3
 * frames before the page's (the eyes leave 200 ms after the clip's next dot starts) and settle - 4
 * frames after it (latency and saccade, 250 ms): -3 .. +14 frames at settleMs 1200. The page only
 * falls behind the plan (dropped frames, a slow personalisation), except by a frame or two at the
 * start, where the wall clock's instructions_ms may end early on the clip clock when the camera
 * stalls; so the calibration tolerates the page 12 frames behind and 5 ahead, the validation 14 and 3.
 */
const CAL_LAG_FRAMES = 9;
const VAL_LAG_FRAMES = 11;
const CLIP_DOT_FRAMES = DOT_FRAMES;
/**
 * Allowed error beyond the validation's: each fixation's (mean offset of its samples) beyond the
 * validation's worst dot, all fixations' together beyond the validation's accuracy (the mean over
 * its dots). cm on the screen; 1 cm is 0.95 deg at 60 cm. The per-fixation margin covers the
 * points between the validation's dots: the lower-centre reading point came out up to 1.0 cm worse
 * than the worst dot (the tracker's downward bias, measured over 10 runs).
 */
const MARGIN_CM = 2.0;
const POOLED_MARGIN_CM = 0.5;
/** Fewest ok samples on a fixation for its error to count (a loaded machine drops frames). */
const MIN_FIX_SAMPLES = 3;
/** A dot window is in step when the synthetic eyes are on its dot (within 0.02, 0.7 cm) in this share of its frames. */
const MIN_IN_STEP = 0.8;
const SHOTS = process.env.WEBEYETRACK_SCREENSHOTS || null;

/** The clip's frames where things start (the plan above). */
function plan() {
  const click = Math.round(LEAD_MS / FRAME_MS);
  const cal = click + CAL_AFTER_CONTINUE_FRAMES + CAL_LAG_FRAMES;
  const val = click + CAL_AFTER_CONTINUE_FRAMES + CAL_TARGETS.length * DOT_FRAMES + VAL_AFTER_CAL_FRAMES + VAL_LAG_FRAMES;
  const reading = val + VAL_TARGETS.length * CLIP_DOT_FRAMES;
  const image = reading + Math.round((READING_POINTS.length * READING_FIX_MS) / FRAME_MS);
  const lastCal = val - (cal + (CAL_TARGETS.length - 1) * CLIP_DOT_FRAMES);
  if (lastCal < CLIP_DOT_FRAMES) throw new Error(`the clip's last calibration dot would be ${lastCal} frames`);
  return { click, cal, lastCal, val, reading, image, done: image };
}

/**
 * The clip's script. Phases: 0 the centre (lead-in; Continue at LEAD_MS, then the calibrate
 * plugin's instructions), 1 calibration dots 1-4, 2 the last calibration dot, held until the
 * validation starts, 3 validation, 4 reading fixations, 5 image fixations, 6 the centre.
 */
function sessionScript() {
  const p = plan();
  const dotMs = CLIP_DOT_FRAMES * FRAME_MS;
  return {
    seed: 41, subject: 'grace_hopper-v173', fps: FPS, width: 640, height: 480, hfov_deg: SCREEN.hfovDeg,
    screen: { width_cm: SCREEN.widthCm, height_cm: SCREEN.heightCm, camera_offset_cm: SCREEN.cameraOffsetCm },
    phases: [
      { type: 'validation', targets: [[0, 0]], dot_ms: p.cal * FRAME_MS },
      { type: 'calibration', targets: CAL_TARGETS.slice(0, -1), dot_ms: dotMs },
      { type: 'calibration', targets: CAL_TARGETS.slice(-1), dot_ms: p.lastCal * FRAME_MS },
      { type: 'validation', targets: VAL_TARGETS, dot_ms: dotMs },
      { type: 'validation', targets: READING_POINTS, dot_ms: READING_FIX_MS },
      { type: 'validation', targets: IMAGE_POINTS, dot_ms: IMAGE_FIX_MS },
      { type: 'validation', targets: [[0, 0]], dot_ms: 2500 },
    ],
  };
}
const READING_PHASE = 4;
const IMAGE_PHASE = 5;

/** Render the clip (cached in build/test-sessions/ while the script is unchanged) and stamp its frame codes. */
function prepareSession() {
  const script = sessionScript();
  const dir = path.join(REPO_ROOT, 'build', 'test-sessions', 'jspsych-groundtruth');
  const want = JSON.stringify(script);
  const coded = path.join(dir, 'coded.y4m');
  if (!(existsSync(coded) && existsSync(path.join(dir, 'script.json')) && readFileSync(path.join(dir, 'script.json'), 'utf8') === want)) {
    rmSync(dir, { recursive: true, force: true });
    mkdirSync(dir, { recursive: true });
    writeFileSync(path.join(dir, 'script.yaml'), want); // JSON is YAML
    try {
      execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'), ['synth', 'session', '--script', path.join(dir, 'script.yaml'), '--out', dir, '--no-webm'], {
        stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, TF_CPP_MIN_LOG_LEVEL: '3' },
      });
    } catch (err) {
      throw new Error(`webeyetrack synth session failed: ${err.stderr?.toString().slice(-2000) ?? err}`, { cause: err });
    }
    stampFrameCodes(path.join(dir, 'session.y4m'), coded);
    rmSync(path.join(dir, 'session.y4m'));
    writeFileSync(path.join(dir, 'script.json'), want);
  }
  const s = readSession(dir);
  return { ...s, coded };
}

/**
 * Page-side probe (serialised: self-contained). On every frame of the tracker's <video>: its code,
 * pass and times (clip, device; from the clip clock); `__clickAt(selector, code, timeoutMs)` clicks
 * an element on the first frame seen with that code (or up to 4 later, when frames were dropped)
 * once the element is enabled; each change of the dot overlay, with the code on screen and the
 * tracker's last sample time; every tracker result (t, state, x, y normalised, distance).
 */
function installProbe() {
  const ext = jsPsych.extensions.webeyetrack; // eslint-disable-line no-undef -- the example's global
  const tracker = ext.tracker;
  const v = tracker.video;
  const P = { frames: [], dots: [], results: [], code: -1, pass: 0, clicks: [], pending: [] };
  window.__gt = P;
  const onFrame = (now, md) => {
    const k = md.clipFrame;
    P.code = k;
    P.pass = md.clipPass;
    P.frames.push([k, md.mediaTime * 1000, md.deviceMediaTime * 1000]);
    for (const c of [...P.pending]) {
      const el = document.querySelector(c.selector);
      if (k >= c.code && k <= c.code + 4 && el && !el.disabled) {
        el.click();
        P.pending.splice(P.pending.indexOf(c), 1);
        P.clicks.push({ selector: c.selector, code: k, pass: P.pass });
        clearTimeout(c.timer);
        c.resolve(k);
      }
    }
    v.requestVideoFrameCallback(onFrame);
  };
  v.requestVideoFrameCallback(onFrame);
  window.__clickAt = (selector, code, timeoutMs) => new Promise((resolve, reject) => {
    const c = { selector, code, resolve };
    c.timer = setTimeout(() => {
      P.pending.splice(P.pending.indexOf(c), 1);
      const el = document.querySelector(selector);
      reject(new Error(`${selector} not clicked at clip frame ${code} within ${timeoutMs} ms (${el ? (el.disabled ? 'disabled' : 'there') : 'absent'}; frame now ${P.code}, pass ${P.pass})`));
    }, timeoutMs);
    P.pending.push(c);
  });
  let last;
  new MutationObserver(() => {
    const d = document.querySelector('.wet-dot');
    const key = d ? `${d.style.left},${d.style.top}` : null;
    if (key !== last) P.dots.push({ key, code: P.code, lastT: tracker.lastSample?.t ?? null });
    last = key;
  }).observe(document.body, { subtree: true, childList: true, attributes: true, attributeFilter: ['style'] });
  tracker.onResult((r) => P.results.push({ t: r.sample.t, state: r.sample.state, x: r.sample.x, y: r.sample.y, faceDistanceCm: r.sample.faceDistanceCm }));
  const o = tracker.options;
  return { screen: o.screen, hfovDeg: o.hfovDeg, focalPx: o.focalPx, inner: [innerWidth, innerHeight] };
}

let server, browser, session;

before(async () => {
  await build();
  session = prepareSession();
  server = await startServer();
  browser = await launchBrowser({ fakeVideo: session.coded });
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

const mean = (a) => a.reduce((x, y) => x + y, 0) / a.length;
const f2 = (v) => v.toFixed(2);

test('/examples/jspsych/ on a synthetic session in real time: trial samples at the ground truth within the validation accuracy', { timeout: 300000 }, async (t) => {
  const p = plan();
  const truth = session.truth;
  assert.ok(truth.length > p.image + Math.round(PAGE.imageMs / FRAME_MS), `the clip (${truth.length} frames) outlasts the plan`);
  const page = await browser.context.newPage();
  await page.setViewportSize(VIEW);
  const errors = [];
  page.on('pageerror', (err) => errors.push(String(err)));
  const q = new URLSearchParams(Object.entries(PAGE).map(([k, v]) => [k, String(v)]));
  await page.addInitScript({ content: clipClockSource({ frames: truth.length, fps: FPS }) });
  await page.goto(`${server.url}/examples/jspsych/?${q}`);
  await page.waitForSelector('#webeyetrack-init-continue', { timeout: 90000 });
  const told = await page.evaluate(installProbe);
  // The screen and camera the tracker assumes are the synthetic session's.
  assert.deepEqual(told.inner, [VIEW.width, VIEW.height]);
  assert.deepEqual(told.screen, { widthCm: SCREEN.widthCm, heightCm: SCREEN.heightCm, widthPx: VIEW.width, heightPx: VIEW.height, cameraOffsetCm: SCREEN.cameraOffsetCm });
  assert.equal(told.focalPx, null);
  assert.equal(told.hfovDeg, session.script.hfov_deg);

  // Continue at the plan's frame (a later pass of the clip if the guide was not 'good' by then).
  await page.waitForSelector('#webeyetrack-init-continue:not([disabled])', { timeout: 90000 });
  const passMs = (truth.length + 10) * FRAME_MS; // a pass of the clip, and a little
  const clicked = await page.evaluate(([c, ms]) => window.__clickAt('#webeyetrack-init-continue', c, ms), [p.click, 2 * passMs]);
  await page.waitForSelector('#reading-text', { timeout: 90000 });
  const done = await page.evaluate(([c, ms]) => window.__clickAt('#jspsych-html-button-response-btngroup button', c, ms), [p.done, passMs]);
  await page.waitForSelector('body[data-finished="true"]', { timeout: 60000 });
  const { data, probe, anomalies } = await page.evaluate(() => ({ data: window.experimentData, probe: window.__gt, anomalies: window.__clipClock.anomalies }));
  assert.deepEqual(anomalies, [], 'every frame code read, the clip clock always increasing');
  const [c0, c1] = probe.clicks;
  t.diagnostic(`Continue at frame ${clicked} (plan ${p.click}) of pass ${c0.pass}, Done at ${done} (plan ${p.done}) of pass ${c1.pass}; clip ${truth.length} frames at ${FPS} fps`);
  assert.equal(c1.pass, c0.pass, 'the page finished the reading page within the pass of the clip it started the calibration in');

  const [init, cal, val, reading, image] = data;
  assert.equal(data.length, 5);
  assert.equal(init.advice, 'good');
  assert.equal(cal.points.length, PAGE.points);
  assert.equal(val.attempts, 1);
  for (const k of ['accuracy_cm', 'accuracy_px', 'accuracy_deg']) assert.ok(Number.isFinite(val[k]), `${k}: ${val[k]}`);

  // Every result's frame, from its media time.
  const codeOfT = new Map(probe.frames.map(([k, tMs]) => [Math.round(tMs * 1000), k]));
  const results = probe.results.map((r) => ({ ...r, k: codeOfT.get(Math.round(r.t * 1000)) ?? null }));
  const coded = results.filter((r) => r.k !== null && r.k < truth.length);
  assert.ok(coded.length >= 0.98 * results.length, `${coded.length} of ${results.length} results have a frame code`);

  // How fast the fake camera played the clip (frame codes per second of media time), from Continue to the end.
  const played = probe.frames.filter(([k]) => k >= clicked);
  const rateFps = ((played.at(-1)[0] - played[0][0]) * 1000) / (played.at(-1)[2] - played[0][2]);
  const spans = [];
  for (let i = 0; i + 30 < played.length; i += 30) spans.push(((played[i + 30][0] - played[i][0]) * 1000) / (played[i + 30][2] - played[i][2]));
  t.diagnostic(`the fake camera played the clip at ${rateFps.toFixed(2)} frames/s of its own time (${Math.min(...spans).toFixed(1)}-${Math.max(...spans).toFixed(1)} over spans of 30 frames; the clip's: ${FPS}); the page saw ${played.length} of its ${played.at(-1)[0] - played[0][0] + 1} frames`);
  if (process.env.WEBEYETRACK_GT_DUMP) writeFileSync(process.env.WEBEYETRACK_GT_DUMP, JSON.stringify({ data, probe }));

  // In step: each dot window (settle .. the next dot) with the eyes on its dot.
  const dots = probe.dots.map((d) => ({ ...d, frame: codeOfT.get(Math.round(d.lastT * 1000)) ?? d.code }));
  const shown = dots.filter((d) => d.key !== null);
  assert.equal(shown.length, CAL_TARGETS.length + VAL_TARGETS.length, `dots shown: ${dots.map((d) => d.key).join(' ')}`);
  const settleFrames = PAGE.settleMs / FRAME_MS;
  const steps = [];
  dots.forEach((d, i) => {
    if (d.key === null) return;
    const [x, y] = d.key.split(',').map((s) => Number.parseFloat(s) / 100 - 0.5);
    const frames = [];
    for (let k = Math.ceil(d.frame + settleFrames); k <= dots[i + 1].frame; k++) frames.push(k);
    const on = frames.filter((k) => Math.hypot(Number(truth[k].target_x) - x, Number(truth[k].target_y) - y) < 0.02).length;
    steps.push({ dot: [x, y], from: frames[0], to: frames.at(-1), share: on / frames.length });
  });
  t.diagnostic(`dot windows (frames; share with the eyes on the dot): ${steps.map((s) => `${s.from}-${s.to} ${f2(s.share)}`).join(', ')}`);
  const worst = steps.reduce((a, s) => (s.share < a.share ? s : a));
  assert.ok(worst.share >= MIN_IN_STEP, `page and clip out of step: the eyes were on the dot ${worst.dot} in ${Math.round(100 * worst.share)} % of its window (frames ${worst.from}-${worst.to})`);

  // The validation again, from the probe's samples and dot windows (the plugin's windows: settle ..
  // the next dot's first sample): the same overall accuracy shows that samples, frames and windows
  // line up; it also gives each dot's accuracy in cm.
  const screenPx = new Screen({ widthCm: SCREEN.widthCm, heightCm: SCREEN.heightCm, widthPx: VIEW.width, heightPx: VIEW.height });
  const valDots = dots.map((d, i) => ({ ...d, next: dots[i + 1] })).filter((d) => d.key !== null).slice(CAL_TARGETS.length);
  const again = validationMetrics(valDots.map((d) => {
    const from = d.lastT + PAGE.settleMs, to = d.next.lastT;
    return { target: d.key.split(',').map((v) => Number.parseFloat(v) / 100 - 0.5), samples: results.filter((r) => r.t >= from && r.t <= to) };
  }), screenPx);
  const perDotCm = again.points.map((pt) => pt.accuracy.cm);
  t.diagnostic(`validation: plugin ${val.accuracy_deg} deg / ${val.accuracy_cm} cm / ${val.accuracy_px} px, precision ${val.precision_deg} deg, data loss ${val.data_loss_pct} %; from the probe ${f2(again.overall.accuracy.cm)} cm, per dot ${perDotCm.map(f2).join(' / ')} cm`);
  assert.ok(Math.abs(again.overall.accuracy.cm - val.accuracy_cm) <= 0.05, `the probe's validation ${f2(again.overall.accuracy.cm)} cm, the plugin's ${val.accuracy_cm} cm`);

  // The trial data's samples are the tracker's results of consecutive frames: align them.
  const W = VIEW.width, H = VIEW.height;
  const px = (nx, ny) => [(nx + 0.5) * W, (ny + 0.5) * H];
  const same = (r, s) => r.state === s.state && (s.state !== 'ok' || px(r.x, r.y).every((v, i) => Math.abs(Math.round(v * 10) / 10 - (i ? s.y : s.x)) < 0.051));
  const cmOf = (dx, dy) => Math.hypot((dx * SCREEN.widthCm) / W, (dy * SCREEN.heightCm) / H);
  const trials = [];
  for (const [trial, phase, points] of [[reading, READING_PHASE, READING_POINTS], [image, IMAGE_PHASE, IMAGE_POINTS]]) {
    const ts = trial.webeyetrack_samples;
    assert.ok(ts.length >= 20, `${trial.task}: ${ts.length} samples`);
    let j0 = -1;
    for (let j = 0; j + ts.length <= results.length && j0 < 0; j++) if (ts.every((s, i) => same(results[j + i], s))) j0 = j;
    assert.ok(j0 >= 0, `${trial.task}: the trial samples are not a run of the tracker's results`);
    const frames = ts.map((_, i) => results[j0 + i].k).filter((k) => k !== null);
    t.diagnostic(`${trial.task}: ${ts.length} samples (${ts.filter((s) => s.state === 'ok').length} ok) from frames ${frames[0]}-${frames.at(-1)} (${frames.length} of ${frames.at(-1) - frames[0] + 1})`);
    const fix = points.map((pt, i) => ({ task: trial.task, index: i, truePx: px(...pt), samples: [] }));
    ts.forEach((s, i) => {
      const r = results[j0 + i];
      const row = r.k === null ? null : truth[r.k];
      if (!row || s.state !== 'ok' || Number(row.phase_index) !== phase || row.saccade !== '0' || Number(row.blink) > 0) return;
      const gaze = px(Number(row.target_x), Number(row.target_y));
      fix[Number(row.dot_index)].samples.push({ x: s.x, y: s.y, cm: cmOf(s.x - gaze[0], s.y - gaze[1]) });
    });
    trials.push(fix);
  }
  const fixations = trials.flat();
  const worstDotCm = Math.max(...perDotCm);
  const tolCm = worstDotCm + MARGIN_CM;
  for (const f of fixations) {
    f.n = f.samples.length;
    f.meanPx = [mean(f.samples.map((s) => s.x)), mean(f.samples.map((s) => s.y))];
    f.errCm = mean(f.samples.map((s) => s.cm));
    f.errPx = mean(f.samples.map((s) => Math.hypot(s.x - f.truePx[0], s.y - f.truePx[1])));
    t.diagnostic(`${f.task} fixation ${f.index} at ${f.truePx.map(Math.round)} px: ${f.n} samples, mean ${f.meanPx.map(Math.round)} px, error ${f2(f.errCm)} cm (${Math.round(f.errPx)} px); allowed ${f2(tolCm)} cm`);
  }
  const all = fixations.flatMap((f) => f.samples.map((s) => s.cm));
  const pooledCm = mean(all);
  t.diagnostic(`trial fixations: ${f2(pooledCm)} cm over ${all.length} samples (allowed ${f2(val.accuracy_cm + POOLED_MARGIN_CM)}), worst fixation ${f2(Math.max(...fixations.map((f) => f.errCm)))} cm (allowed ${f2(tolCm)})`);
  for (const f of fixations) {
    assert.ok(f.n >= MIN_FIX_SAMPLES, `${f.task} fixation ${f.index}: only ${f.n} ok samples on it`);
    assert.ok(f.errCm <= tolCm, `${f.task} fixation ${f.index} at ${f.truePx.map(Math.round)} px: mean error ${f2(f.errCm)} cm > the validation's worst dot ${f2(worstDotCm)} cm + ${MARGIN_CM} cm`);
  }
  assert.ok(pooledCm <= val.accuracy_cm + POOLED_MARGIN_CM, `trial fixations: ${f2(pooledCm)} cm > validation ${val.accuracy_cm} cm + ${POOLED_MARGIN_CM} cm`);
  // The criterion can fail: answering each trial's mean gaze all along would miss by more.
  for (const fix of trials) {
    const c = [mean(fix.flatMap((f) => f.samples.map((s) => s.x))), mean(fix.flatMap((f) => f.samples.map((s) => s.y)))];
    const constCm = Math.max(...fix.map((f) => cmOf(c[0] - f.truePx[0], c[1] - f.truePx[1])));
    t.diagnostic(`${fix[0].task}: a constant answer at the trial's mean gaze would be ${f2(constCm)} cm off at worst`);
    assert.ok(constCm > tolCm, `${fix[0].task}: a constant answer would be ${f2(constCm)} cm off at worst, the bound is ${f2(tolCm)} cm`);
  }
  // Separate: each fixation's mean gaze is nearest its own point among its trial's fixation points.
  for (const fix of trials) {
    for (const f of fix) {
      const d = fix.map((g) => Math.hypot(f.meanPx[0] - g.truePx[0], f.meanPx[1] - g.truePx[1]));
      const nearest = fix[d.indexOf(Math.min(...d))];
      assert.equal(nearest.index, f.index, `${f.task} fixation ${f.index}: its mean gaze ${f.meanPx.map(Math.round)} px is nearer fixation ${nearest.index}'s point ${nearest.truePx.map(Math.round)}`);
    }
  }
  assert.deepEqual(browser.blocked, [], `requests outside 127.0.0.1: ${browser.blocked.join(', ')}`);
  assert.deepEqual(errors, [], `page errors: ${errors.join(' | ')}`);
  if (SHOTS) await drawFigure(page, image, fixations.filter((f) => f.task === 'free-viewing'), val);
  await page.close();
});

/** The free-viewing samples over the image (its box from the trial's targets), per fixation. */
async function drawFigure(page, image, fixations, val) {
  const box = image.webeyetrack_targets['#jspsych-image-keyboard-response-stimulus'];
  const radiusPx = (val.accuracy_cm * VIEW.width) / SCREEN.widthCm;
  await page.evaluate(async ({ box, fixations, radiusPx, caption, view }) => {
    const colours = ['#e6194b', '#3cb44b', '#4363d8', '#f58231', '#911eb4'];
    const svg = [`<svg xmlns="http://www.w3.org/2000/svg" width="${view.width}" height="${view.height}" style="position:fixed;inset:0">`];
    fixations.forEach((f, i) => {
      const c = colours[i % colours.length];
      for (const s of f.samples) svg.push(`<circle cx="${s.x}" cy="${s.y}" r="5" fill="${c}" stroke="#fff"/>`);
      svg.push(`<circle cx="${f.truePx[0]}" cy="${f.truePx[1]}" r="${radiusPx}" fill="none" stroke="${c}" stroke-width="3" stroke-dasharray="8 5"/>`);
      svg.push(`<path d="M${f.truePx[0] - 12} ${f.truePx[1]}h24M${f.truePx[0]} ${f.truePx[1] - 12}v24" stroke="#000" stroke-width="4"/>`);
    });
    svg.push(`<rect x="0" y="${view.height - 44}" width="${view.width}" height="44" fill="#fff" opacity="0.85"/>`);
    svg.push(`<text x="16" y="${view.height - 16}" font-family="sans-serif" font-size="18">${caption}</text></svg>`);
    document.body.innerHTML = `<img src="/examples/jspsych/coffee.jpg" style="position:fixed;left:${box.x}px;top:${box.y}px;width:${box.width}px;height:${box.height}px;opacity:0.65">${svg.join('')}`;
    await document.querySelector('img').decode();
  }, {
    box, fixations, radiusPx, view: VIEW,
    caption: `Free-viewing trial: the extension's gaze samples (dots) for each known fixation (+); dashed: the validation's accuracy, ${val.accuracy_cm} cm`,
  });
  await page.screenshot({ path: path.join(SHOTS, 'jspsych_groundtruth.png') });
}
