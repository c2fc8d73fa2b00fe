// node --test tests/server/js/ : the participant upload queue (web/public/study/upload_queue.js).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { MemoryStore, UploadQueue, backoffMs, classify } from '../../../web/public/study/upload_queue.js';

/** A fake server that stores each (seq) once, like the real one, and fails on demand. */
function fakeServer({ failPattern = () => false } = {}) {
  const stored = new Map();
  let calls = 0;
  const send = async (batch) => {
    calls += 1;
    const fail = failPattern(calls, batch);
    if (fail === 'network') return { ok: false, status: 0 };
    if (fail === 'lost-ack') { // stored, but the answer never reaches the client
      if (!stored.has(batch.seq)) stored.set(batch.seq, structuredClone(batch));
      return { ok: false, status: 0 };
    }
    if (fail) return { ok: false, status: fail };
    if (stored.has(batch.seq)) return { ok: true, status: 200 }; // duplicate
    stored.set(batch.seq, structuredClone(batch));
    return { ok: true, status: 201 };
  };
  return { send, stored, calls: () => calls };
}

const fastTimers = { setTimeout: (f, ms) => setTimeout(f, Math.min(ms, 5)), clearTimeout };

function allSamples(stored) {
  return [...stored.values()].sort((a, b) => a.seq - b.seq).flatMap((b) => b.samples.map((s) => s.t_ms));
}

test('classify and backoff', () => {
  assert.equal(classify(201), 'ack');
  assert.equal(classify(200), 'ack');
  for (const s of [0, 408, 429, 500, 503]) assert.equal(classify(s), 'retry');
  for (const s of [401, 409, 422]) assert.equal(classify(s), 'reject');
  assert.equal(backoffMs(0, 250, 30000, () => 0.5), 250);
  assert.equal(backoffMs(3, 250, 30000, () => 0.5), 2000);
  assert.equal(backoffMs(20, 250, 30000, () => 0.5), 30000);
});

test('every sample arrives exactly once through network errors and lost acks', async () => {
  const server = fakeServer({ failPattern: (n) => (n % 3 === 0 ? 'network' : n % 4 === 0 ? 'lost-ack' : n % 7 === 0 ? 503 : false) });
  const store = new MemoryStore();
  const q = await new UploadQueue({ session: 's1', send: server.send, store, batchMs: 10, timers: fastTimers,
    baseMs: 1 }).init();
  q.start();
  const expected = [];
  for (let i = 0; i < 300; i += 1) {
    q.addSample({ t_ms: i * 33.3, x: 0, y: 0, state: 'open' });
    expected.push(i * 33.3);
    if (i % 50 === 0) await new Promise((r) => setTimeout(r, 12));
  }
  assert.equal(await q.flush(5000), true);
  await q.stop();
  assert.deepEqual(allSamples(server.stored), expected);
  assert.ok(q.stats.retries > 0);
  assert.equal(q.pending, 0);
  assert.deepEqual(await store.listBatches('s1'), []);
});

test('a reload resumes stored batches and keeps numbering', async () => {
  const store = new MemoryStore();
  const down = fakeServer({ failPattern: () => 'network' });
  const q1 = await new UploadQueue({ session: 's2', send: down.send, store, timers: fastTimers, baseMs: 1 }).init();
  q1.addSample({ t_ms: 1, x: 0, y: 0 });
  await q1.seal();
  q1.addMarker({ t_ms: 2, kind: 'custom' });
  await q1.seal();
  q1.addSample({ t_ms: 3, x: 0, y: 0 }); // still in memory when the page dies: this one is lost by design
  assert.equal((await store.listBatches('s2')).length, 2);

  const up = fakeServer();
  const q2 = await new UploadQueue({ session: 's2', send: up.send, store, timers: fastTimers }).init();
  assert.equal(q2.pending, 2);
  q2.start();
  q2.addSample({ t_ms: 4, x: 0, y: 0 });
  assert.equal(await q2.flush(2000), true);
  await q2.stop();
  assert.deepEqual([...up.stored.keys()].sort(), [0, 1, 2]);
  assert.deepEqual(up.stored.get(2).samples.map((s) => s.t_ms), [4]);
});

test('refused session halts and keeps data; invalid batches are dropped and counted', async () => {
  const store = new MemoryStore();
  const refuse = fakeServer({ failPattern: () => 401 });
  const q = await new UploadQueue({ session: 's3', send: refuse.send, store, timers: fastTimers }).init();
  q.start();
  q.addSample({ t_ms: 1, x: 0, y: 0 });
  await q.seal();
  await new Promise((r) => setTimeout(r, 30));
  assert.equal(q.halted, true);
  assert.equal((await store.listBatches('s3')).length, 1);
  await q.stop();

  const invalid = fakeServer({ failPattern: (_n, b) => (b.seq === 0 ? 422 : false) });
  const q2 = await new UploadQueue({ session: 's4', send: invalid.send, store, timers: fastTimers }).init();
  q2.start();
  q2.addSample({ t_ms: 1, x: 0, y: 0 });
  await q2.seal();
  q2.addSample({ t_ms: 2, x: 0, y: 0 });
  assert.equal(await q2.flush(2000), true);
  await q2.stop();
  assert.equal(q2.stats.rejected, 1);
  assert.deepEqual([...invalid.stored.keys()], [1]);
});

test('a full buffer is sealed early (server batch limit)', async () => {
  const server = fakeServer();
  const q = await new UploadQueue({ session: 's5', send: server.send, maxSamples: 10, timers: fastTimers }).init();
  q.start();
  for (let i = 0; i < 25; i += 1) q.addSample({ t_ms: i, x: 0, y: 0 });
  assert.equal(await q.flush(2000), true);
  await q.stop();
  assert.deepEqual([...server.stored.values()].map((b) => b.samples.length), [10, 10, 5]);
});

test('fixations travel in the batches with the samples; batches without them carry no field', async () => {
  const server = fakeServer();
  const q = await new UploadQueue({ session: 's-fix', send: server.send, store: new MemoryStore(), timers: fastTimers, baseMs: 1 }).init();
  q.start();
  q.addSample({ t_ms: 1, x: 0, y: 0, state: 'ok', head_yaw_deg: 3 });
  await q.seal();
  q.addFixation({ fixation_id: 4, onset_ms: 0, duration_ms: 120, x: 0.1, y: -0.1, n_samples: 4 });
  await q.seal();
  assert.equal(await q.flush(2000), true);
  await q.stop();
  const [b0, b1] = [...server.stored.values()].sort((a, b) => a.seq - b.seq);
  assert.equal('fixations' in b0, false);
  assert.deepEqual(b1.fixations, [{ fixation_id: 4, onset_ms: 0, duration_ms: 120, x: 0.1, y: -0.1, n_samples: 4 }]);
  assert.equal(b0.samples[0].head_yaw_deg, 3);
});

test('a transient error is cleared from the status once a batch goes through again', async () => {
  let fail = 2;
  const send = async () => (fail-- > 0 ? { ok: false, status: 0 } : { ok: true, status: 201 });
  const states = [];
  const fast = { setTimeout: (f) => setTimeout(f, 0), clearTimeout };
  const q = await new UploadQueue({ session: 's-clear', send, store: new MemoryStore(), timers: fast, baseMs: 1, onState: (s) => states.push(s) }).init();
  q.start();
  q.addSample({ t_ms: 1, x: 0, y: 0 });
  assert.equal(await q.flush(5000), true);
  await q.stop();
  assert.ok(states.some((s) => s.lastError === 'HTTP network error'), JSON.stringify(states));
  assert.equal(states.at(-1).lastError, null);
  assert.equal(q.stats.retries, 2);
});
