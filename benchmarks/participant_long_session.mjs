// A long participant-page session with the upload queue, the network cut in the middle (issue #17):
// the study server, the participant page with the shipped tracker on Chromium's fake webcam, a
// study of image stimuli lasting --minutes in all, and Playwright's offline emulation for
// --cut-minutes halfway through the stimuli. Measured while it runs (every --every seconds): the
// page's and each worker's JS heap after a forced full GC (DevTools protocol), the batches waiting
// in IndexedDB, the queue's status line. At the end, from the server: every sample the page sent
// stored exactly once (the union of the distinct batches seen on the wire, batch numbers 0..N-1
// without a gap, equals the export's rows, t_ms for t_ms, with no duplicate), the queue drained,
// the session completed.
//
//   node benchmarks/participant_long_session.mjs [--minutes 60] [--cut-minutes 5] [--every 20]
//        [--video clip.y4m] [--out build/bench/participant_long_session.json]
//
// Writes the JSON report and a PNG (heaps and backlog over time, the cut shaded) next to it.

import { execFileSync } from 'node:child_process';
import { mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';

import { build } from '../web/build.mjs';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, startServer, tempDir } from '../web/test/browser/harness.js';
import { heapWindowLines, heapWindows, watchWorkerHeaps } from './worker_heaps.mjs';

const { values: args } = parseArgs({
  options: {
    minutes: { type: 'string', default: '60' },
    'cut-minutes': { type: 'string', default: '5' },
    every: { type: 'string', default: '20' },
    video: { type: 'string' },
    out: { type: 'string', default: path.join(REPO_ROOT, 'build', 'bench', 'participant_long_session.json') },
  },
});
const minutes = Number(args.minutes);
const cutMinutes = Number(args['cut-minutes']);
const everyS = Number(args.every);
if (!(minutes > 0) || !(cutMinutes >= 0) || !(cutMinutes < minutes) || !(everyS > 0)) throw new Error('need --minutes > --cut-minutes >= 0 and --every > 0');
const totalMs = minutes * 60000;
const nStimuli = Math.ceil(totalMs / 600000); // the server's limit is 10 minutes a stimulus
const stimulusMs = Math.round(totalMs / nStimuli);
const log = (...a) => console.log(`[${new Date().toISOString().slice(11, 19)}]`, ...a);

await build();
const tmp = tempDir('webeyetrack-long-');
const clip = args.video ? path.resolve(args.video) : makeFakeWebcam(path.join(tmp, 'astronaut.y4m'), ['--frames', '60', '--fps', '30']);
const server = await startServer();
const researcher = execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'), ['admin', '--data-dir', server.dataDir, 'create-researcher', 'long-session-bench'], { encoding: 'utf8' }).trim().split('\n').pop().trim();
async function api(method, url, body, raw = false) {
  const isForm = body instanceof FormData;
  const r = await fetch(`${server.url}${url}`, {
    method, headers: { Authorization: `Bearer ${researcher}`, ...(body && !isForm ? { 'Content-Type': 'application/json' } : {}) },
    body: body ? (isForm ? body : JSON.stringify(body)) : undefined,
  });
  const text = await r.text();
  if (!r.ok) throw new Error(`${method} ${url}: ${r.status} ${text}`);
  return raw ? text : JSON.parse(text);
}

const study = await api('POST', '/api/studies', {
  name: 'long session', consent_text: 'benchmark',
  screen: { require_fullscreen: false, measure_screen_size: false, min_width_px: 800, min_height_px: 600 },
  calibration: { n_calibration_points: 9, n_validation_points: 5, point_duration_ms: 1500, max_accuracy_deg: 30 },
});
const png = readFileSync(path.join(REPO_ROOT, 'web', 'public', 'examples', 'jspsych', 'coffee.jpg'), { encoding: null });
for (let i = 0; i < nStimuli; i++) {
  const form = new FormData();
  form.append('image', new Blob([png], { type: 'image/jpeg' }), `scene${i}.jpg`);
  form.append('name', `scene ${i + 1}`);
  form.append('duration_ms', String(stimulusMs));
  await api('POST', `/api/studies/${study.id}/stimuli/upload`, form);
}
const [link] = await api('POST', `/api/studies/${study.id}/links`, { count: 1 });

const browser = await launchBrowser({ fakeVideo: clip });
const report = { minutes, cutMinutes, nStimuli, stimulusMs, memory: [], cut: null, wire: {}, errors: [] };
try {
  const page = await browser.context.newPage();
  page.on('pageerror', (e) => report.errors.push(String(e)));
  const cdp = await browser.context.newCDPSession(page);
  const workers = await watchWorkerHeaps(browser.context, page);
  // every batch on the wire (retries included): seq -> its samples' t_ms
  /** @type {Map<number, number[]>} */
  const sent = new Map();
  let posts = 0, failedPosts = 0, wireSamples = 0;
  const statuses = {};
  page.on('request', (req) => {
    if (req.method() !== 'POST' || !req.url().endsWith('/api/participant/session/batches')) return;
    posts++;
    const b = JSON.parse(req.postData() ?? '{}');
    const t = (b.samples ?? []).map((s) => s.t_ms);
    const prev = sent.get(b.seq);
    if (prev && JSON.stringify(prev) !== JSON.stringify(t)) report.errors.push(`batch ${b.seq} sent twice with different samples`);
    if (!prev) wireSamples += t.length;
    sent.set(b.seq, t);
  });
  page.on('requestfailed', (req) => { if (req.url().endsWith('/session/batches')) failedPosts++; });
  page.on('response', (r) => { if (r.url().endsWith('/session/batches')) statuses[r.status()] = (statuses[r.status()] ?? 0) + 1; });

  await page.goto(link.url);
  await page.click('#consent-yes');
  await page.waitForSelector('#camera-ok:not([disabled])', { timeout: 60000 });
  await page.click('#camera-ok');
  if (await page.isVisible('#screen-skip')) await page.click('#screen-skip');
  log(`study ${study.id}: ${nStimuli} image stimuli x ${(stimulusMs / 60000).toFixed(1)} min; calibrating`);
  const phase = () => page.evaluate(() => ({
    done: document.body.dataset.done === 'true',
    error: document.getElementById('step-error').classList.contains('active') ? document.getElementById('error-text').textContent : null,
    go: document.getElementById('step-instructions').classList.contains('active'),
    stimulus: !document.getElementById('stimulus-image').hidden,
    queue: document.getElementById('queue-status').textContent,
  }));
  for (let deadline = Date.now() + 240000; ;) {
    const st = await phase();
    if (st.error) throw new Error(`page error: ${st.error}`);
    if (st.stimulus) break;
    if (st.go) await page.click('#instructions-go');
    if (Date.now() > deadline) throw new Error('the stimuli did not start within 4 minutes');
    await page.waitForTimeout(250);
  }
  const t0 = Date.now();
  const cutAt = totalMs / 2 - (cutMinutes * 60000) / 2;
  log(`stimuli started; network cut planned at ${(cutAt / 60000).toFixed(1)} min for ${cutMinutes} min`);
  const pendingInIdb = () => page.evaluate(() => new Promise((resolve) => {
    const req = indexedDB.open('webeyetrack-uploads');
    req.onsuccess = () => {
      const db = req.result;
      if (!db.objectStoreNames.contains('batches')) { db.close(); resolve(null); return; }
      const c = db.transaction('batches').objectStore('batches').count();
      c.onsuccess = () => { db.close(); resolve(c.result); };
      c.onerror = () => { db.close(); resolve(null); };
    };
    req.onerror = () => resolve(null);
  }));
  let offline = false;
  for (;;) {
    const s = (Date.now() - t0) / 1000;
    if (cutMinutes > 0 && !offline && !report.cut && s * 1000 >= cutAt) {
      await browser.context.setOffline(true);
      offline = true;
      report.cut = { fromS: s };
      log('network cut');
    } else if (offline && s * 1000 >= cutAt + cutMinutes * 60000) {
      await browser.context.setOffline(false);
      offline = false;
      report.cut.toS = s;
      log('network back');
    }
    await cdp.send('HeapProfiler.collectGarbage');
    const heap = await cdp.send('Runtime.getHeapUsage');
    const w = await workers.sample();
    const st = await phase();
    const entry = { s, jsHeapBytes: heap.usedSize, trackerHeapBytes: w['webeyetrack-tracker'] ?? null, landmarkHeapBytes: w['webeyetrack-landmarks'] ?? null, pendingBatches: await pendingInIdb(), batchesSeen: sent.size, samplesSeen: wireSamples, offline, queue: st.queue };
    report.memory.push(entry);
    if (report.memory.length % 15 === 1) log(`${(s / 60).toFixed(1)} min: page heap ${(entry.jsHeapBytes / 1e6).toFixed(2)} MB, workers ${((entry.trackerHeapBytes ?? 0) / 1e6).toFixed(2)} / ${((entry.landmarkHeapBytes ?? 0) / 1e6).toFixed(2)} MB, ${entry.pendingBatches} batches waiting; ${st.queue}`);
    if (st.error) throw new Error(`page error: ${st.error}`);
    if (st.done) break;
    if (s > minutes * 60 + cutMinutes * 60 + 900) throw new Error('the session did not finish 15 minutes after its end');
    await page.waitForTimeout(everyS * 1000);
  }
  report.wallS = (Date.now() - t0) / 1000;

  report.finalQueue = (await phase()).queue;
  report.pendingAtEnd = await pendingInIdb();
  report.wire = { posts, failedPosts, statuses, distinctBatches: sent.size };

  // what the server stored
  const [sess] = await api('GET', `/api/studies/${study.id}/sessions`);
  const csv = await api('GET', `/api/sessions/${sess.id}/export/csv`, undefined, true);
  const lines = csv.trim().split('\n');
  const col = lines[0].split(',').indexOf('t_ms');
  const stored = lines.slice(1).map((l) => Number(l.split(',')[col]));
  // the tracker's delivered rate over the stimuli: stored samples (one per processed frame) between
  // the first stimulus onset and the last offset (the session's markers), per second
  const mcsv = (await api('GET', `/api/sessions/${sess.id}/export/csv?table=markers`, undefined, true)).trim().split('\n');
  const mh = mcsv[0].split(',');
  const mk = mcsv.slice(1).map((l) => l.split(',')).map((c) => ({ t: Number(c[mh.indexOf('t_ms')]), kind: c[mh.indexOf('kind')] }));
  const on = Math.min(...mk.filter((m) => m.kind === 'stimulus_onset').map((m) => m.t));
  const off = Math.max(...mk.filter((m) => m.kind === 'stimulus_offset').map((m) => m.t));
  report.samplesPerSecond = stored.filter((t) => t >= on && t <= off).length / ((off - on) / 1000);
  // whether the participant page ran cross-origin isolated (it asks for it when every stimulus is ours)
  report.crossOriginIsolated = sess.device?.cross_origin_isolated ?? null;
  const seqs = [...sent.keys()].sort((a, b) => a - b);
  const wireT = seqs.flatMap((q) => sent.get(q));
  const sortNum = (a) => [...a].sort((x, y) => x - y);
  const storedSorted = sortNum(stored), wireSorted = sortNum(wireT);
  const key = (v) => v.toFixed(3);
  report.server = {
    status: sess.status, nSamples: sess.n_samples, exportRows: stored.length,
    uniqueT: new Set(stored.map(key)).size,
    wireSamples: wireT.length,
    seqContiguous: seqs.every((q, i) => q === i),
    maxSeq: seqs.at(-1) ?? null,
    identical: storedSorted.length === wireSorted.length && storedSorted.every((v, i) => Math.abs(v - wireSorted[i]) < 1e-3),
  };
} finally {
  report.blocked = browser.blocked;
  await browser.close();
  await server.stop();
  rmSync(tmp, { recursive: true, force: true });
}

report.heapWindows = heapWindows(report.memory, minutes * 60);
for (const line of heapWindowLines(report.heapWindows)) log(line);
mkdirSync(path.dirname(args.out), { recursive: true });
writeFileSync(args.out, JSON.stringify(report, null, 2));
const sv = report.server;
log(`session ${sv.status}; ${sv.exportRows} samples stored, ${sv.uniqueT} distinct t_ms; ${sv.wireSamples} samples in ${report.wire.distinctBatches} distinct batches on the wire (seq 0..${sv.maxSeq}, contiguous ${sv.seqContiguous}); stored == sent: ${sv.identical}`);
log(`tracker rate over the stimuli: ${report.samplesPerSecond.toFixed(2)} samples/s; page cross-origin isolated: ${report.crossOriginIsolated}`);
log(`wire: ${report.wire.posts} POSTs, ${report.wire.failedPosts} failed (network), statuses ${JSON.stringify(report.wire.statuses)}; waiting at the end: ${report.pendingAtEnd}; "${report.finalQueue}"`);
log(`page errors: ${report.errors.length}; requests outside 127.0.0.1: ${report.blocked.length}`);
const plot = args.out.replace(/\.json$/, '') + '.png';
const py = `
import json, sys
import matplotlib; matplotlib.use("Agg")
import matplotlib.pyplot as plt
r = json.load(open(sys.argv[1])); m = r["memory"]
fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
for key, label in (("jsHeapBytes", "page"), ("trackerHeapBytes", "tracker worker"), ("landmarkHeapBytes", "landmark worker")):
    pts = [(p["s"] / 60, p[key] / 1e6) for p in m if p.get(key) is not None]
    ax[0].plot([a for a, _ in pts], [b for _, b in pts], label=label)
ax[0].set_xlabel("minutes into the stimuli"); ax[0].set_ylabel("JS heap after GC (MB)"); ax[0].set_ylim(bottom=0); ax[0].legend()
ax[1].plot([p["s"] / 60 for p in m], [p["pendingBatches"] or 0 for p in m]); ax[1].set_xlabel("minutes into the stimuli"); ax[1].set_ylabel("batches waiting in IndexedDB")
if r.get("cut"):
    for a in ax: a.axvspan(r["cut"]["fromS"] / 60, r["cut"].get("toS", r["cut"]["fromS"]) / 60, color="0.85", label="network cut")
fig.suptitle(f"participant page, {r['minutes']} min, network cut {r['cutMinutes']} min: {r['server']['exportRows']} samples stored once" if r["server"]["identical"] else "participant page: stored != sent")
fig.tight_layout(); fig.savefig(sys.argv[2], dpi=110)
`;
execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'python'), ['-c', py, args.out, plot]);
log(`report: ${path.relative(REPO_ROOT, args.out)}, plot: ${path.relative(REPO_ROOT, plot)}`);
const ok = sv.identical && sv.seqContiguous && sv.uniqueT === sv.exportRows && report.pendingAtEnd === 0 && sv.status === 'completed' && report.errors.length === 0;
process.exitCode = ok ? 0 : 1;
