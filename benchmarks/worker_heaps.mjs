// Post-GC JS heap of a page's dedicated workers, through the DevTools protocol (performance.memory
// does not exist in workers). Playwright's CDPSession has no per-worker session, so this attaches
// to the page's workers in the protocol's non-flattened mode and talks to each through
// Target.sendMessageToTarget: HeapProfiler.collectGarbage, then Runtime.getHeapUsage. Workers are
// told apart by the name they were opened with (openModuleWorker's `name`, e.g.
// 'webeyetrack-tracker', 'webeyetrack-landmarks').
//
//   const heaps = await watchWorkerHeaps(context, page);   // before the page opens its workers
//   await heaps.sample()  ->  {'webeyetrack-tracker': 812345, 'webeyetrack-landmarks': 2345678}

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
  cdp.on('Target.receivedMessageFromTarget', (e) => {
    const m = JSON.parse(e.message);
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
  return {
    workers: () => [...workers.values()],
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
