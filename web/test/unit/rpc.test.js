// The worker protocol (web/src/rpc.js) over a real MessageChannel, and worker failure on a fake Worker.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createRpc, serveRpc, withTransfer } from '../../src/rpc.js';

function pair(handlers) {
  const { port1, port2 } = new MessageChannel();
  const stop = serveRpc(port2, handlers);
  const rpc = createRpc(port1, { name: 'test' });
  return { rpc, stop, close: () => { rpc.close(); port2.close(); } };
}

test('call resolves with the handler result, fields arrive as sent', async () => {
  const { rpc, close } = pair({ add: ({ a, b }) => a + b, echo: async (f) => f, nothing: () => undefined });
  try {
    assert.equal(await rpc.call('add', { a: 2, b: 3 }), 5);
    assert.deepEqual(await rpc.call('echo', { id: 'mine', type: 'also mine' }), { id: 'mine', type: 'also mine' });
    assert.equal(await rpc.call('nothing'), null);
    assert.equal(rpc.pending, 0);
  } finally {
    close();
  }
});

test('answers are matched by id even when handlers finish out of order', async () => {
  const { rpc, close } = pair({ wait: ({ ms, v }) => new Promise((r) => setTimeout(() => r(v), ms)) });
  try {
    const slow = rpc.call('wait', { ms: 40, v: 'slow' });
    const fast = rpc.call('wait', { ms: 1, v: 'fast' });
    assert.equal(rpc.pending, 2);
    assert.deepEqual(await Promise.all([slow, fast]), ['slow', 'fast']);
  } finally {
    close();
  }
});

test('a handler error rejects that call only, with its name and message', async () => {
  const { rpc, close } = pair({
    bad: () => { throw new RangeError('x out of range'); },
    badAsync: async () => { throw new Error('async boom'); },
    ok: () => 'fine',
  });
  try {
    await assert.rejects(rpc.call('bad'), (e) => e instanceof Error && e.name === 'RangeError' && e.message === 'x out of range');
    await assert.rejects(rpc.call('badAsync'), /async boom/);
    await assert.rejects(rpc.call('missing'), /unknown request 'missing'.*bad, badAsync, ok/);
    await assert.rejects(rpc.call('toString'), /unknown request 'toString'/);
    assert.equal(await rpc.call('ok'), 'fine');
    assert.equal(rpc.failure, null);
  } finally {
    close();
  }
});

test('an uncloneable result becomes an error answer, not a hang', async () => {
  const { rpc, close } = pair({ fn: () => ({ f: () => 1 }) });
  try {
    await assert.rejects(rpc.call('fn'), /could not be cloned|DataCloneError/i);
  } finally {
    close();
  }
});

test('withTransfer moves buffers back (the worker copy is detached)', async () => {
  let kept;
  const { rpc, close } = pair({ buf: ({ n }) => { kept = new Float64Array(n).fill(7); return withTransfer({ data: kept }, [kept.buffer]); } });
  try {
    const r = await rpc.call('buf', { n: 4 });
    assert.deepEqual(Array.from(r.data), [7, 7, 7, 7]);
    assert.equal(kept.byteLength, 0);
  } finally {
    close();
  }
});

test('transfer list on call detaches the sender buffer', async () => {
  const { rpc, close } = pair({ len: ({ data }) => data.length });
  try {
    const data = new Uint8ClampedArray(16);
    assert.equal(await rpc.call('len', { data }, [data.buffer]), 16);
    assert.equal(data.byteLength, 0);
  } finally {
    close();
  }
});

/** A Worker stand-in: records posts, lets the test fire events. */
class FakeWorker extends EventTarget {
  constructor() { super(); this.posted = []; this.terminated = false; }
  postMessage(m) { this.posted.push(m); }
  terminate() { this.terminated = true; }
}

test('worker failure rejects every pending call and every later call', async () => {
  const w = new FakeWorker();
  const rpc = createRpc(w, { name: 'tracker' });
  const a = rpc.call('init', { x: 1 });
  const b = rpc.call('frame');
  assert.deepEqual(w.posted[0], { rpc: 1, id: 1, type: 'init', fields: { x: 1 } });
  const ev = new Event('error');
  ev.message = 'Failed to load module script';
  w.dispatchEvent(ev);
  await assert.rejects(a, /tracker worker failed: Failed to load module script/);
  await assert.rejects(b, /tracker worker failed/);
  await assert.rejects(rpc.call('memory'), /tracker worker failed/);
  assert.equal(w.posted.length, 2, 'nothing is posted to a failed worker');
  assert.match(rpc.failure.message, /Failed to load/);
  // an answer arriving late is ignored
  w.dispatchEvent(new MessageEvent('message', { data: { rpc: 1, id: 1, ok: true, result: 1 } }));
});

test('an error event without a message (module worker 404) still names the worker', async () => {
  const w = new FakeWorker();
  const rpc = createRpc(w, { name: 'landmark' });
  const p = rpc.call('init');
  w.dispatchEvent(new Event('error'));
  await assert.rejects(p, /landmark worker failed: could not start/);
});

test('close rejects pending calls, terminates the worker, and later calls fail', async () => {
  const w = new FakeWorker();
  const rpc = createRpc(w);
  const p = rpc.call('slow');
  rpc.close(new Error('tracker disposed'));
  await assert.rejects(p, /tracker disposed/);
  await assert.rejects(rpc.call('x'), /tracker disposed/);
  assert.equal(w.terminated, true);
});

test('messages that are not RPC envelopes are ignored on both sides', async () => {
  const w = new FakeWorker();
  const rpc = createRpc(w);
  const p = rpc.call('a');
  w.dispatchEvent(new MessageEvent('message', { data: { id: 1, ok: true, result: 'foreign' } }));
  w.dispatchEvent(new MessageEvent('message', { data: { rpc: 1, id: 1, ok: true, result: 'ours' } }));
  assert.equal(await p, 'ours');
});

test('a postMessage that throws rejects that call', async () => {
  const w = new FakeWorker();
  w.postMessage = () => { throw new DOMException('could not clone', 'DataCloneError'); };
  const rpc = createRpc(w);
  await assert.rejects(rpc.call('x', { f: () => 1 }), /could not clone/);
  assert.equal(rpc.pending, 0);
});
