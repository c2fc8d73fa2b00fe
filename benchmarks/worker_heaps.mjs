// Post-GC JS heap of a page's dedicated workers, through the DevTools protocol (performance.memory
// does not exist in workers). Playwright's CDPSession has no per-worker session, so this attaches
// to the page's workers in the protocol's non-flattened mode and talks to each through
// Target.sendMessageToTarget: HeapProfiler.collectGarbage, then Runtime.getHeapUsage. Workers are
// told apart by the name they were opened with (openModuleWorker's `name`, e.g.
// 'webeyetrack-tracker', 'webeyetrack-landmarks').
//
//   const heaps = await watchWorkerHeaps(context, page);   // before the page opens its workers
//   await heaps.sample()  ->  {'webeyetrack-tracker': 812345, 'webeyetrack-landmarks': 2345678}
//   await heaps.snapshot('page' | worker name)  ->  objects by constructor (heapSummary), after a GC
//   diffSummaries(a, b)  ->  what grew between two snapshots, largest first

/**
 * @param {import('playwright-core').BrowserContext} context
 * @param {import('playwright-core').Page} page
 * @returns {Promise<{sample: () => Promise<Record<string, number>>, workers: () => string[]}>}
 */
export async function watchWorkerHeaps(context, page) {
  const cdp = await context.newCDPSession(page);
  /** @type {Map<string, string>} sessionId -> worker name (or url) */
  const workers = new Map();
  /** @type {Map<number, {resolve: (v: any) => void, reject: (e: Error) => void}>} */
  const pending = new Map();
  let nextId = 1;
  const send = (sessionId, method, params = {}) => new Promise((resolve, reject) => {
    const id = nextId++;
    pending.set(id, { resolve, reject });
    cdp.send('Target.sendMessageToTarget', { sessionId, message: JSON.stringify({ id, method, params }) }).catch((e) => {
      pending.delete(id);
      reject(e);
    });
  });
  /** @type {Map<string, string[]>} sessionId -> heap snapshot chunks being received */
  const chunks = new Map();
  cdp.on('Target.receivedMessageFromTarget', (e) => {
    const m = JSON.parse(e.message);
    if (m.method === 'HeapProfiler.addHeapSnapshotChunk') { chunks.get(e.sessionId)?.push(m.params.chunk); return; }
    const p = pending.get(m.id);
    if (!p) return;
    pending.delete(m.id);
    if (m.error) p.reject(new Error(`${m.error.message} (${m.error.code})`));
    else p.resolve(m.result);
  });
  cdp.on('Target.attachedToTarget', (e) => {
    if (e.targetInfo.type !== 'worker') return;
    workers.set(e.sessionId, e.targetInfo.url);
    // the worker's own name, once it runs (blob: URLs say nothing)
    send(e.sessionId, 'Runtime.evaluate', { expression: 'self.name', returnByValue: true })
      .then((r) => { if (r?.result?.value) workers.set(e.sessionId, r.result.value); })
      .catch(() => {});
  });
  cdp.on('Target.detachedFromTarget', (e) => workers.delete(e.sessionId));
  await cdp.send('Target.setAutoAttach', { autoAttach: true, waitForDebuggerOnStart: false, flatten: false });
  const pageChunks = [];
  cdp.on('HeapProfiler.addHeapSnapshotChunk', (e) => pageChunks.push(e.chunk));
  return {
    workers: () => [...workers.values()],
    /** @param {string} which  'page' or a worker's name @returns {Promise<Map<string, {count: number, bytes: number}>>} */
    async snapshot(which) {
      if (which === 'page') {
        pageChunks.length = 0;
        await cdp.send('HeapProfiler.collectGarbage');
        await cdp.send('HeapProfiler.takeHeapSnapshot', { reportProgress: false });
        return heapSummary(JSON.parse(pageChunks.splice(0).join('')));
      }
      const sessionId = [...workers].find(([, n]) => n === which)?.[0];
      if (!sessionId) throw new Error(`no worker named ${which} (have ${[...workers.values()].join(', ')})`);
      chunks.set(sessionId, []);
      await send(sessionId, 'HeapProfiler.collectGarbage');
      await send(sessionId, 'HeapProfiler.takeHeapSnapshot', { reportProgress: false });
      const text = chunks.get(sessionId).join('');
      chunks.delete(sessionId);
      return heapSummary(JSON.parse(text));
    },
    async sample() {
      /** @type {Record<string, number>} */
      const out = {};
      for (const [sessionId, name] of [...workers]) {
        try {
          await send(sessionId, 'HeapProfiler.collectGarbage');
          const u = await send(sessionId, 'Runtime.getHeapUsage');
          out[name] = u.usedSize;
        } catch {
          // the worker ended between listing and asking
        }
      }
      return out;
    },
  };
}

/**
 * Objects of a V8 heap snapshot grouped by node type and name (the constructor for objects):
 * how many and their self size. Written here because the snapshot format is V8's own (no library
 * on npm reads it without DevTools' front end).
 * @param {{snapshot: {meta: {node_fields: string[], node_types: any[]}}, nodes: number[], strings: string[]}} snap
 * @returns {Map<string, {count: number, bytes: number}>}
 */
export function heapSummary(snap) {
  const f = snap.snapshot.meta.node_fields;
  const types = snap.snapshot.meta.node_types[0];
  const width = f.length, iType = f.indexOf('type'), iName = f.indexOf('name'), iSize = f.indexOf('self_size');
  const out = new Map();
  for (let i = 0; i < snap.nodes.length; i += width) {
    const type = types[snap.nodes[i + iType]];
    const name = type === 'object' || type === 'closure' || type === 'native' ? snap.strings[snap.nodes[i + iName]] : '';
    const key = `${type}${name ? ` ${name}` : ''}`;
    const e = out.get(key) ?? { count: 0, bytes: 0 };
    e.count++;
    e.bytes += snap.nodes[i + iSize];
    out.set(key, e);
  }
  return out;
}

/**
 * What grew from snapshot a to snapshot b, by self size, largest first.
 * @param {Map<string, {count: number, bytes: number}>} a @param {Map<string, {count: number, bytes: number}>} b
 * @returns {{key: string, count: number, bytes: number}[]}
 */
export function diffSummaries(a, b, top = 12) {
  const keys = new Set([...a.keys(), ...b.keys()]);
  return [...keys].map((key) => ({ key, count: (b.get(key)?.count ?? 0) - (a.get(key)?.count ?? 0), bytes: (b.get(key)?.bytes ?? 0) - (a.get(key)?.bytes ?? 0) }))
    .sort((x, y) => Math.abs(y.bytes) - Math.abs(x.bytes)).slice(0, top);
}

/** The memory series' heap fields: the page's and each worker's. */
export const HEAP_SERIES = { page: 'jsHeapBytes', 'tracker worker': 'trackerHeapBytes', 'landmark worker': 'landmarkHeapBytes' };

/**
 * Post-GC heap minimum per window (what stays reachable, without the GC sawtooth) of each heap in
 * `memory` ([{s, jsHeapBytes, trackerHeapBytes, landmarkHeapBytes}]): windows of 10 minutes, or a
 * sixth of runs shorter than 20 minutes. A heap with no value is left out.
 * @param {{s: number}[]} memory @param {number} totalS
 * @returns {{windowS: number, series: Record<string, {minBytes: number[], lastMinusFirstBytes: number | null}>}}
 */
export function heapWindows(memory, totalS) {
  const windowS = totalS >= 1200 ? 600 : totalS / 6;
  const series = {};
  for (const [label, key] of Object.entries(HEAP_SERIES)) {
    if (!memory.some((p) => Number.isFinite(p[key]))) continue;
    const mins = [];
    for (let w0 = 0; w0 < totalS - 1e-6; w0 += windowS) {
      const v = memory.filter((p) => p.s >= w0 && p.s < w0 + windowS && Number.isFinite(p[key])).map((p) => p[key]);
      if (v.length) mins.push(Math.min(...v));
    }
    series[label] = { minBytes: mins, lastMinusFirstBytes: mins.length >= 2 ? mins.at(-1) - mins[0] : null };
  }
  return { windowS, series };
}

/** One line per heap of heapWindows()'s result. @returns {string[]} */
export function heapWindowLines({ windowS, series }) {
  return Object.entries(series).map(([label, { minBytes, lastMinusFirstBytes: g }]) =>
    `${label} JS heap, post-GC minimum per ${(windowS / 60).toFixed(1)} min: ${minBytes.map((b) => (b / 1e6).toFixed(2)).join(', ')} MB; last - first ${g === null ? '-' : (g / 1e6).toFixed(2)} MB`);
}
