// The pipelined frame loop (web/src/tracker/frame_loop.js) with fake stages on a simulated clock:
// the stages overlap, throughput is the slowest stage's, every frame is delivered, dropped (and
// counted, with its bitmap closed) or failed, and the latency window is bounded by count.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { FrameLoop } from '../../src/tracker/frame_loop.js';
import { INITIAL_CAPACITY, SampleHistory } from '../../src/tracker/history.js';
import { RateMeter, RollingWindow } from '../../src/tracker/stats.js';

/** Discrete-event clock: sleep(ms) resolves when the simulation reaches that time. */
class Sim {
  constructor() { this.t = 0; this.events = []; this.seq = 0; }
  now = () => this.t;
  at(t, fn) { this.events.push({ t, fn, seq: this.seq++ }); }
  sleep(ms) { return new Promise((resolve) => this.at(this.t + ms, resolve)); }
  async run(until) {
    for (;;) {
      await new Promise((r) => setImmediate(r)); // let promise chains settle
      this.events.sort((a, b) => a.t - b.t || a.seq - b.seq);
      const e = this.events[0];
      if (!e || e.t > until) break;
      this.events.shift();
      this.t = e.t;
      e.fn();
    }
    this.t = until;
  }
}

class FakeBitmap {
  constructor(id) { this.id = id; this.closed = false; this.width = 640; this.height = 480; }
  close() { this.closed = true; }
}

/** A loop whose landmark stage takes `lmMs` and tracker stage `trMs` (per frame, or functions of the frame number). */
function rig({ lmMs, trMs, window = 120, where = 'worker', holdInput = undefined, failLandmarks = () => false, failTracker = () => false }) {
  const sim = new Sim();
  const bitmaps = [];
  const delivered = [];
  const errors = [];
  let lmActive = 0, trActive = 0, overlap = 0;
  /** [start, end] of every landmark run */
  const runs = [];
  const landmarks = {
    where, backend: 'fake',
    async detect(bitmap, tMs) {
      const run = [sim.t, null];
      runs.push(run);
      lmActive++;
      if (trActive) overlap++;
      const ms = typeof lmMs === 'function' ? lmMs(tMs) : lmMs;
      await sim.sleep(ms);
      run[1] = sim.t;
      lmActive--;
      if (failLandmarks(tMs)) throw new Error(`landmarks failed on ${tMs}`);
      return { result: { facePresent: true, landmarksPx: new Float64Array(3), numFaces: 1, width: 640, height: 480 }, bitmap, pixels: null, ms };
    },
    close() {},
  };
  const loop = new FrameLoop({
    landmarks,
    now: sim.now,
    window,
    holdInput,
    async process(frame) {
      trActive++;
      if (lmActive) overlap++;
      const ms = typeof trMs === 'function' ? trMs(frame.tMs) : trMs;
      await sim.sleep(ms);
      trActive--;
      if (failTracker(frame.tMs)) throw new Error(`tracker failed on ${frame.tMs}`);
      frame.bitmap?.close(); // as the worker does
      return { sample: { t: frame.tMs }, events: [], features: null, timings: { geometry: 1, eyePatch: 2, model: ms - 3 } };
    },
    deliver: (r, timings) => delivered.push({ t: r.sample.t, at: sim.t, timings }),
    onError: (err) => errors.push(err.message),
  });
  let offered = 0;
  /** Camera at `fps` for `seconds`, every frame offered at its capture time. */
  const camera = (fps, seconds) => {
    const period = 1000 / fps;
    for (let k = 0; k * period < seconds * 1000; k++) {
      sim.at(k * period, () => {
        offered++;
        loop.offer(() => { const b = new FakeBitmap(k); bitmaps.push(b); return b; }, k * period, sim.t);
      });
    }
  };
  return { sim, loop, delivered, errors, bitmaps, camera, runs, get offered() { return offered; }, get overlap() { return overlap; } };
}

test('stages overlap: throughput is the slowest stage (landmarks 100 ms, tracker 60 ms), not their sum', async () => {
  const r = rig({ lmMs: 100, trMs: 60, holdInput: true });
  r.camera(30, 10);
  await r.sim.run(20000);
  await r.loop.drain();
  const perS = r.delivered.length / 10;
  assert.ok(perS > 9.8 && perS <= 10.1, `${perS} samples/s; sequential would be ${1000 / 160}`);
  assert.ok(r.overlap > 50, 'the tracker stage ran while the landmark stage worked on the next frame');
  const s = r.loop.stats();
  assert.equal(r.offered, s.frames + s.dropped + s.failed, 'every frame delivered, dropped or failed');
  assert.equal(s.drops.superseded, 0, 'the tracker is faster: nothing waits in the slot');
  assert.equal(s.drops.landmarksBusy, s.dropped);
  assert.ok(r.bitmaps.every((b) => b.closed), 'dropped frames\' bitmaps are closed');
  // capture -> result: up to one landmark period in the input slot, then landmarks + tracker
  assert.ok(s.latency.p50 >= 160 && s.latency.p95 <= 260 + 1e-9, `latency p50 ${s.latency.p50}, p95 ${s.latency.p95}`);
  assert.equal(s.stages.landmarks.p50, 100);
  assert.deepEqual(r.delivered.map((d) => d.t), [...r.delivered.map((d) => d.t)].sort((a, b) => a - b), 'in order');
  assert.equal(r.loop.lastTimings.landmarks, 100);
  assert.equal(r.loop.lastTimings.worker, 60);
  assert.equal(r.loop.lastTimings.wait, 0);
  assert.ok(r.loop.lastTimings.total >= 160);
  assert.equal(r.loop.lastTimings.dropped, s.dropped);
});

test('a main-thread landmark stage: no frame is held (it would be stale), the next camera frame goes in', async () => {
  const r = rig({ lmMs: 100, trMs: 60, where: 'main' });
  r.camera(30, 10);
  await r.sim.run(20000);
  await r.loop.drain();
  const s = r.loop.stats();
  const perS = r.delivered.length / 10;
  // a landmark run of 100 ms, then up to one camera frame (33 ms) until the next frame arrives
  assert.ok(perS > 7 && perS < 8, `${perS} samples/s`);
  assert.equal(r.offered, s.frames + s.dropped + s.failed);
  assert.equal(r.bitmaps.length, s.frames, 'a frame dropped while the stage is busy is never captured');
  assert.equal(s.latency.p50, 160, 'capture to result: landmarks + tracker, no frame waits');
  assert.equal(s.latency.p95, 160);
  assert.ok(r.overlap > 50, 'the stages still overlap');
});

test('adaptive holding: held frames while the landmark stage keeps up with the camera, none once it is slower', async () => {
  /** idle time between one landmark run's end and the next one's start, per run after the first */
  const gaps = (r) => r.runs.slice(1).map((run, i) => run[0] - r.runs[i][1]);
  // slower than the camera (45 ms against 33): holding runs it back to back, adaptive leaves gaps
  const held = rig({ lmMs: 45, trMs: 10, holdInput: true });
  const adaptive = rig({ lmMs: 45, trMs: 10, holdInput: 'adaptive' });
  for (const r of [held, adaptive]) { r.camera(30, 10); await r.sim.run(20000); await r.loop.drain(); }
  assert.ok(gaps(held).every((g) => g === 0), 'held: every run starts the moment the previous ends');
  const idle = gaps(adaptive).slice(2);
  assert.ok(idle.every((g) => g > 0), 'adaptive: the stage waits for the next camera frame');
  assert.ok(adaptive.loop.frameIntervalMs > 33.2 && adaptive.loop.frameIntervalMs < 33.5, `${adaptive.loop.frameIntervalMs}`);
  assert.equal(adaptive.loop.holding, false);
  const s = adaptive.loop.stats();
  assert.equal(adaptive.offered, s.frames + s.dropped + s.failed, 'every frame delivered, dropped or failed');
  assert.ok(adaptive.bitmaps.every((b) => b.closed), 'dropped frames\' bitmaps are closed');
  assert.ok(s.latency.p95 <= 45 + 10 + 1e-9, `no frame waits: latency p95 ${s.latency.p95}`);
  // keeping up (25 ms), or slow at first and then keeping up: adaptive holds again
  const fast = rig({ lmMs: 25, trMs: 10, holdInput: 'adaptive' });
  const recovers = rig({ lmMs: (t) => (t < 3000 ? 45 : 25), trMs: 10, holdInput: 'adaptive' });
  for (const r of [fast, recovers]) { r.camera(30, 10); await r.sim.run(20000); await r.loop.drain(); }
  assert.equal(fast.loop.holding, true);
  assert.ok(fast.delivered.length >= 295, `${fast.delivered.length} of 300 frames`);
  assert.equal(recovers.loop.holding, true, 'holding resumes once the stage keeps up');
  // the defaults: adaptive for a worker stage, never on the main thread
  assert.equal(rig({ lmMs: 1, trMs: 1 }).loop.holdInput, 'adaptive');
  assert.equal(rig({ lmMs: 1, trMs: 1, where: 'main' }).loop.holdInput, false);
});

test('a slow tracker stage: the freshest frame waits, an older waiting one is dropped as superseded', async () => {
  const r = rig({ lmMs: 30, trMs: 100 });
  r.camera(30, 10);
  await r.sim.run(20000);
  await r.loop.drain();
  const s = r.loop.stats();
  const perS = r.delivered.length / 10;
  assert.ok(perS > 9.5 && perS <= 10.1, `${perS} samples/s, the tracker's rate`);
  assert.ok(s.drops.superseded > 100, `superseded ${s.drops.superseded}`);
  assert.equal(r.offered, s.frames + s.dropped + s.failed);
  const superseded = r.bitmaps.filter((b) => !r.delivered.some((d) => d.t === b.id * (1000 / 30)));
  assert.ok(superseded.length >= s.drops.superseded);
  assert.ok(r.bitmaps.every((b) => b.closed), 'every bitmap is closed, dropped ones included');
  assert.equal(r.bitmaps.length, r.offered, 'each frame is captured once, at its time');
  assert.ok(s.latency.p95 <= 30 + 30 + 100 + 100 + 1e-9, `latency p95 ${s.latency.p95}: at most one frame of waiting per slot`);
  assert.ok(s.stages.wait.p50 > 0);
});

test('latency percentiles over a window bounded by count', async () => {
  // latency grows by 1 ms per frame: landmarks 10 + k ms, one frame at a time (camera slower than the stages)
  const r = rig({ lmMs: (tMs) => 10 + tMs / 1000, trMs: 5, window: 10 });
  r.camera(1, 50);
  await r.sim.run(60000);
  await r.loop.drain();
  const s = r.loop.stats();
  assert.equal(s.frames, 50);
  assert.equal(s.dropped, 0);
  assert.equal(s.latency.count, 10, 'only the last 10 frames');
  // last 10 latencies: 15 + 40 ... 15 + 49 -> p50 59.5, p95 63.55 (linear between order statistics)
  assert.ok(Math.abs(s.latency.p50 - 59.5) < 1e-9, `${s.latency.p50}`);
  assert.ok(Math.abs(s.latency.p95 - 63.55) < 1e-9, `${s.latency.p95}`);
  assert.equal(r.loop.latency.values.length, 10, 'storage is the window, not the session');
});

test('a failing stage is reported and counted, its bitmap closed, and the loop goes on', async () => {
  const r = rig({ lmMs: 10, trMs: 10, failLandmarks: (t) => t === 3000, failTracker: (t) => t === 5000 });
  r.camera(1, 10);
  await r.sim.run(20000);
  await r.loop.drain();
  const s = r.loop.stats();
  assert.equal(s.failed, 2);
  assert.equal(s.frames, 8);
  assert.deepEqual(r.errors, ['landmarks failed on 3000', 'tracker failed on 5000']);
  assert.ok(r.bitmaps.every((b) => b.closed));
});

test('step(): one frame through both stages, nothing dropped; live frames meanwhile are dropped and counted', async () => {
  const r = rig({ lmMs: 50, trMs: 50, holdInput: true });
  const p = r.loop.step(() => new FakeBitmap('x'), 1);
  await new Promise((res) => setImmediate(res));
  assert.equal(r.loop.offer(() => new FakeBitmap('y'), 2), false, 'the landmark stage is busy');
  const run = r.sim.run(1000);
  const result = await p;
  await run;
  assert.equal(result.sample.t, 1);
  assert.equal(r.loop.frames, 1);
  assert.equal(r.loop.drops.landmarksBusy, 1);
  const bad = rig({ lmMs: 1, trMs: 1, failLandmarks: () => true });
  const failing = assert.rejects(bad.loop.step(() => new FakeBitmap(0), 0), /landmarks failed/);
  await bad.sim.run(100);
  await failing;
  assert.equal(bad.loop.stats().failed, 1);
  assert.ok(bad.loop.idle);
});

test('RollingWindow: numpy-style percentiles, bounded storage', () => {
  const w = new RollingWindow(10);
  assert.deepEqual(w.summary(), { p50: null, p95: null, count: 0 });
  for (let v = 1; v <= 10; v++) w.push(v);
  assert.equal(w.percentile(50), 5.5);
  assert.ok(Math.abs(w.percentile(95) - 9.55) < 1e-12);
  assert.equal(w.percentile(0), 1);
  assert.equal(w.percentile(100), 10);
  for (let v = 11; v <= 25; v++) w.push(v);
  assert.equal(w.count, 10);
  assert.equal(w.percentile(0), 16);
  assert.throws(() => new RollingWindow(0), RangeError);
});

test('SampleHistory is bounded by age and by count', () => {
  const h = new SampleHistory({ maxAgeMs: 1000, maxCount: 5 });
  for (let t = 0; t < 20; t++) h.push({ t: 0 }); // a clock that does not advance
  assert.equal(h.length, 5);
  h.clear();
  for (let t = 0; t <= 3000; t += 500) h.push({ t });
  assert.deepEqual(h.samples.map((s) => s.t), [2000, 2500, 3000]);
  assert.deepEqual(h.between(2400, 3000).map((s) => s.t), [2500, 3000]);
});

test('SampleHistory keeps what validation reads, in a ring allocated once', () => {
  const h = new SampleHistory({ maxAgeMs: 1e9, maxCount: 4 });
  const states = ['ok', 'blink', 'noFace', 'uncalibrated', 'ok', 'ok'];
  states.forEach((state, t) => h.push({ t, state, x: state === 'ok' ? t / 10 : null, y: state === 'ok' ? -t / 10 : null, faceDistanceCm: state === 'noFace' ? null : 50 + t, headPose: { yawDeg: 1 } }));
  // the ring wrapped: the 4 newest, oldest first, nulls and states as pushed
  assert.deepEqual(h.samples, [
    { t: 2, x: null, y: null, state: 'noFace', faceDistanceCm: null },
    { t: 3, x: null, y: null, state: 'uncalibrated', faceDistanceCm: 53 },
    { t: 4, x: 0.4, y: -0.4, state: 'ok', faceDistanceCm: 54 },
    { t: 5, x: 0.5, y: -0.5, state: 'ok', faceDistanceCm: 55 },
  ]);
  assert.deepEqual(h.between(3, 4).map((s) => s.t), [3, 4]);
  const buffer = h._t.buffer;
  for (let t = 6; t < 1000; t++) h.push({ t, state: 'ok', x: 0, y: 0 });
  assert.equal(h._t.buffer, buffer, 'no reallocation');
  assert.deepEqual(h.samples.map((s) => s.t), [996, 997, 998, 999]);
  // the default limits fit the first allocation; a huge maxCount (keep everything) grows on demand
  assert.equal(new SampleHistory({ maxAgeMs: 120000, maxCount: 10000 })._cap, 10000);
  const big = new SampleHistory({ maxAgeMs: 1e9, maxCount: 1e9 });
  assert.equal(big._cap, INITIAL_CAPACITY);
  for (let t = 0; t < 3 * INITIAL_CAPACITY; t++) big.push({ t, state: t % 2 ? 'ok' : 'blink', x: t % 2 ? t : null, y: 0 });
  assert.equal(big.length, 3 * INITIAL_CAPACITY);
  assert.equal(big._cap, 4 * INITIAL_CAPACITY);
  const kept = big.samples;
  assert.ok(kept.every((s, k) => s.t === k && (k % 2 ? s.x === k : s.x === null && s.state === 'blink')));
  // growing a ring that has wrapped keeps the order
  const w = new SampleHistory({ maxAgeMs: 10000, maxCount: 1e9 });
  for (let t = 0; t < 20000; t++) w.push({ t, state: 'ok', x: t, y: 0 });
  w.maxAgeMs = 1e9;
  for (let t = 20000; t < 30000; t++) w.push({ t, state: 'ok', x: t, y: 0 });
  assert.ok(w._cap > INITIAL_CAPACITY);
  const ts = w.samples.map((s) => s.t);
  assert.equal(ts.length, 20001); // 9999..29999: the age bound kept t >= 19999 - 10000 before it was lifted
  const xs = w.samples.map((s) => s.x);
  assert.ok(ts.every((t, k) => t === 9999 + k && xs[k] === t));
});

test('RateMeter: events per second over the last full second', () => {
  let t = 0;
  const m = new RateMeter(() => t);
  for (; t <= 1000; t += 100) m.tick();
  assert.equal(m.value, 11);
});
