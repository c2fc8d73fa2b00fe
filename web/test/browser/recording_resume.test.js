// The recording upload survives a reload (issue #16): chunks are in IndexedDB before they are sent,
// and a reloaded participant page (which has no link any more) finishes what is stored.
//   1. Reload mid-upload: chunk PUTs from index 2 on are cut off (aborted), the task ends, the
//      page waits for the video; reload; the stored recording is completed, chunks 0 and 1 are
//      not sent again, and the server's video has the SHA-256 of the chunks stored before the reload.
//   2. Reload mid-recording: the page is reloaded while the dots run; the stored part is
//      completed as an interrupted recording (its rows on the stored file's frames) and exported.

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { REPO_ROOT, launchBrowser, startServer, tempDir } from './harness.js';
import { api, createResearcher, driveParticipant, installMediaSpy } from './recording_flow.js';

const CONSENT = 'Video of my face may be recorded during the dot task.';
let server, browser, researcher, work;

before(async () => {
  work = tempDir('webeyetrack-rec-resume-');
  server = await startServer();
  researcher = createResearcher(server);
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (work) rmSync(work, { recursive: true, force: true });
});

async function setup(name) {
  const study = await api(server, researcher, 'POST', '/api/studies', {
    name, consent_text: 'Consent for the test.', screen: { require_fullscreen: false },
    calibration: { n_calibration_points: 5, n_validation_points: 4, point_duration_ms: 300, max_accuracy_deg: 30 },
    recording: { enabled: true, consent_text: CONSENT, tasks: ['grid', 'pursuit'] },
  });
  const [link] = await api(server, researcher, 'POST', `/api/studies/${study.id}/links`, { count: 1 });
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  const puts = []; // [phase, index] of every chunk PUT sent
  let phase = 'first load';
  page.on('request', (r) => { if (r.method() === 'PUT' && r.url().includes('/chunks/')) puts.push([phase, Number(r.url().split('/').pop())]); });
  await page.addInitScript(installMediaSpy);
  return { study, link, page, errors, puts, setPhase: (p) => { phase = p; } };
}

/** What this browser's recording store holds (meta states, chunk count, SHA-256 of the chunks in order). */
const storeDump = () => (async () => {
  const { IndexedDBRecordingStore, concatBytes, sha256Hex } = await import('/static/study/recording_core.js');
  const s = new IndexedDBRecordingStore();
  const out = [];
  for (const m of await s.listMeta()) {
    const chunks = await s.listChunks(m.uid);
    out.push({ uid: m.uid, state: m.state, chunks: chunks.length, sent: chunks.filter((c) => c.sent).length, sha256: await sha256Hex(concatBytes(chunks.map((c) => c.bytes))), parts: (await s.listParts(m.uid)).length });
  }
  return out;
})();

/** Drive the page until `until(page)` resolves true (checked on every turn of the drive). */
async function driveUntil(page, until) {
  const r = await driveParticipant(page, { recording: 'accept', timeoutMs: 120000, stopWhen: until });
  assert.ok(r.stopped, `the page finished before the reload: ${r.steps.join(' > ')}`);
}

async function exported(studyId) {
  const r = await fetch(`${server.url}/api/studies/${studyId}/export/dataset`, { headers: { Authorization: `Bearer ${researcher}` } });
  assert.equal(r.status, 200);
  const zip = path.join(work, `dataset-${studyId}.zip`);
  writeFileSync(zip, Buffer.from(await r.arrayBuffer()));
  return JSON.parse(execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'python'), ['-c', `
import csv, io, json, sys, zipfile, hashlib, cv2
z = zipfile.ZipFile(sys.argv[1]); ds = json.loads(z.read("dataset.json")); (p,) = ds["participants"]; sub = p["participant"]
v = z.read(f"{sub}/video.webm"); open(sys.argv[2], "wb").write(v)
cap = cv2.VideoCapture(sys.argv[2]); n = 0
while cap.read()[0]: n += 1
print(json.dumps({"sha256": hashlib.sha256(v).hexdigest(), "listed_sha256": p["sha256"], "decoded": n,
  "rows": list(csv.DictReader(io.StringIO(z.read(f"{sub}/frames.csv").decode()))),
  "events": list(csv.DictReader(io.StringIO(z.read(f"{sub}/events.csv").decode())))}))`, zip, path.join(work, `v-${studyId}.webm`)], { encoding: 'utf8' }));
}

test('a reload mid-upload: the stored chunks are sent after the reload, only those the server lacks', { timeout: 240000 }, async (t) => {
  const { study, link, page, errors, puts, setPhase } = await setup('Resume mid-upload');
  let cut = true;
  await page.route((u) => /\/recordings\/[^/]+\/chunks\/\d+$/.test(u.pathname), (route) => {
    const index = Number(route.request().url().split('/').pop());
    return cut && index >= 2 ? route.abort('internetdisconnected') : route.continue();
  });
  await page.goto(`${server.url}/study/?source=pointer&rec_pace=0.3#${link.token}`);
  await driveUntil(page, (p) => p.evaluate(() => /Uploading the video recording/.test(document.getElementById('upload-status')?.textContent ?? '')));
  await page.waitForTimeout(1000);
  const before = await page.evaluate(storeDump);
  t.diagnostic(`before the reload: ${JSON.stringify(before)}; PUTs ${puts.length}`);
  assert.equal(before.length, 1);
  assert.equal(before[0].state, 'stopped', 'the recorder stopped, the timeline is stored');
  assert.ok(before[0].chunks >= 4, `${before[0].chunks} chunks stored`);
  assert.equal(before[0].sent, 2, 'chunks 0 and 1 went through');
  const [state] = await api(server, researcher, 'GET', `/api/studies/${study.id}/recordings`);
  assert.deepEqual([state.complete, state.chunks], [false, 2]);
  setPhase('after reload');
  cut = false;
  const t0 = Date.now();
  await page.reload();
  await page.waitForFunction(() => document.body.dataset.done === 'true', null, { timeout: 60000, polling: 200 });
  t.diagnostic(`after the reload: complete in ${Date.now() - t0} ms`);
  assert.match(await page.textContent('#upload-status'), /video recording is uploaded/);
  const [done] = await api(server, researcher, 'GET', `/api/studies/${study.id}/recordings`);
  assert.equal(done.complete, true);
  assert.equal(done.chunks, before[0].chunks);
  const resent = puts.filter(([p, i]) => p === 'after reload' && i < 2);
  assert.deepEqual(resent, [], 'chunks the server had are not sent again');
  assert.deepEqual(await page.evaluate(storeDump), [], 'the stored copy is deleted once complete');
  const x = await exported(study.id);
  assert.equal(x.sha256, before[0].sha256, 'the server\'s video is the chunks stored before the reload');
  assert.equal(x.listed_sha256, x.sha256);
  assert.ok(x.decoded > 20 && x.rows.length > 20, `${x.decoded} frames, ${x.rows.length} rows`);
  assert.ok(!x.events.some((e) => e.kind === 'interrupted'));
  assert.deepEqual(errors, []);
  await page.close();
});

test('a reload mid-recording: the stored part is completed as an interrupted recording', { timeout: 240000 }, async (t) => {
  const { study, link, page, errors } = await setup('Resume mid-recording');
  await page.goto(`${server.url}/study/?source=pointer#${link.token}`);
  // reload once 3 chunks (1 s each) are stored, a few seconds into the 25 s of dots
  await driveUntil(page, async (p) => (await p.evaluate(storeDump))[0]?.chunks >= 3);
  const before = await page.evaluate(storeDump);
  t.diagnostic(`before the reload: ${JSON.stringify(before)}; page ${JSON.stringify(await page.evaluate(() => ({ media: window.__media, step: document.querySelector('.step.active')?.id, stage: !document.getElementById('stage').hidden, rec: window.webeyetrackRecording ?? null })))}`);
  assert.equal(before[0]?.state, 'recording');
  assert.ok(before[0].chunks >= 3 && before[0].parts >= 3, JSON.stringify(before));
  await page.reload();
  await page.waitForFunction(() => document.body.dataset.done === 'true', null, { timeout: 60000, polling: 200 });
  const [done] = await api(server, researcher, 'GET', `/api/studies/${study.id}/recordings`);
  assert.equal(done.complete, true);
  const x = await exported(study.id);
  t.diagnostic(`interrupted recording: ${x.decoded} frames decoded, ${x.rows.length} rows, events ${x.events.map((e) => e.kind).join(',')}`);
  assert.equal(x.sha256, before[0].sha256);
  assert.ok(x.events.some((e) => e.kind === 'interrupted'));
  assert.ok(x.rows.length >= 10 && x.decoded >= x.rows.length, `${x.rows.length} rows, ${x.decoded} frames`);
  // rows on the stored file's frames: increasing indices within the file
  const idx = x.rows.map((r) => Number(r.i));
  assert.ok(idx.every((i, k) => i < x.decoded && (k === 0 || i > idx[k - 1])), JSON.stringify(idx.slice(0, 20)));
  assert.ok(x.rows.some((r) => r.task === 'grid' && r.target_x !== ''));
  assert.deepEqual(await page.evaluate(storeDump), []);
  assert.deepEqual(errors, []);
  await page.close();
});

test('leaving the study during the recording stops it at once; what was recorded is uploaded as interrupted', { timeout: 240000 }, async (t) => {
  const { study, link, page, errors } = await setup('Leave mid-recording');
  page.on('dialog', (d) => d.accept()); // "Leave the study now?"
  await page.goto(`${server.url}/study/?source=pointer#${link.token}`);
  await driveUntil(page, async (p) => (await p.evaluate(storeDump))[0]?.chunks >= 3);
  const t0 = Date.now();
  await page.click('#leave');
  await page.waitForSelector('#step-declined.active', { timeout: 20000 });
  const tookMs = Date.now() - t0;
  // the recorder is inactive, the camera off, and no dot is drawn any more
  const after = await page.evaluate(() => ({
    tracks: [...document.querySelectorAll('video')].flatMap((v) => v.srcObject?.getTracks?.() ?? []).filter((tr) => tr.readyState === 'live').length,
    dot: document.getElementById('target').classList.contains('visible'),
  }));
  assert.equal(after.tracks, 0, 'camera tracks still live after leaving');
  assert.equal(after.dot, false);
  const [rec] = await api(server, researcher, 'GET', `/api/studies/${study.id}/recordings`);
  t.diagnostic(`left after ${tookMs} ms; recording ${JSON.stringify(rec)}`);
  assert.equal(rec.complete, true, 'the recorded part is completed (an interrupted recording)');
  const x = await exported(study.id);
  assert.ok(x.events.some((e) => e.kind === 'aborted'), x.events.map((e) => e.kind).join(','));
  assert.ok(!x.events.some((e) => e.kind === 'tasks_end'));
  const [sess] = await api(server, researcher, 'GET', `/api/studies/${study.id}/sessions`);
  assert.equal(sess.status, 'aborted');
  assert.deepEqual(errors, []);
  await page.close();
});
