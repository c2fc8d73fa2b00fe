// How MediaRecorder's WebM timestamps line up with requestVideoFrameCallback in Chromium (the
// recording task's alignment rule, docs/study/recording.md "Browser side"), measured on a clip
// whose frames carry their index in their pixels (frame_code.js), played as the fake webcam:
//   - start() called inside a frame callback: the first recorded frame is the next frame
//     presented (checked over several starts);
//   - every presented frame's WebM timestamp = its mediaTime minus frame 0's, truncated to ms;
//   - the page's own WebM reader (recording_core.js webmFrameTimestamps) gives OpenCV's timestamps;
//   - TimelineBuilder.snapTo settles frame 0 and puts each row on its frame of the file.

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { FRAME_CODE, codeReaderSource, stampFrameCodes } from './frame_code.js';
import { REPO_ROOT, launchBrowser, makeFakeWebcam, tempDir } from './harness.js';
import { startStaticServer } from './static_server.js';

const STARTS = 6;
let dir, site, browser;

before(async () => {
  dir = tempDir('webeyetrack-rec-timing-');
  // 240 frames (16 s at 15 frames/s): a 1.2 s recording below sees a code twice only if the camera repeats a frame
  const clip = path.join(dir, 'coded.y4m');
  stampFrameCodes(makeFakeWebcam(path.join(dir, 'clip.y4m'), ['--frames', '240']), clip);
  writeFileSync(path.join(dir, 'index.html'), '<!doctype html><meta charset="utf-8"><title>timing</title>');
  site = await startStaticServer({ '/static/': path.join(REPO_ROOT, 'web', 'public'), '/': dir });
  browser = await launchBrowser({ fakeVideo: clip });
});

after(async () => {
  await browser?.close();
  await site?.stop();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

test(`MediaRecorder vs requestVideoFrameCallback: frame 0 and the WebM timestamps (${STARTS} recordings)`, { timeout: 240000 }, async (t) => {
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${site.url}index.html`);
  await page.addScriptTag({ content: codeReaderSource() });
  await page.evaluate(async () => {
    const stream = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 } });
    const v = document.createElement('video');
    v.muted = true;
    v.srcObject = stream;
    await v.play();
    Object.assign(window, { stream, v, ctx: new OffscreenCanvas(v.videoWidth, v.videoHeight).getContext('2d', { willReadFrequently: true }) });
  });
  const results = [];
  for (let n = 0; n < STARTS; n++) {
    const r = await page.evaluate(async ({ bits, block }) => {
      const { TimelineBuilder, webmFrameTimestamps, concatBytes } = await import('/static/study/recording_core.js');
      const { v, stream, ctx } = window;
      const seen = [];
      const tl = new TimelineBuilder();
      const chunks = [];
      let rec = null, armed = null, stopAt = null;
      await new Promise((resolve) => {
        const onFrame = (now, md) => {
          ctx.drawImage(v, 0, 0);
          const k = window.__readCode(ctx, v.videoWidth, v.videoHeight, bits, block);
          seen.push({ k, mt: md.mediaTime });
          if (seen.length < 4) tl.preFrame(md.mediaTime);
          else if (!rec) {
            rec = new MediaRecorder(stream, { mimeType: 'video/webm;codecs=vp8' });
            rec.ondataavailable = (e) => { if (e.data.size) chunks.push(e.data); };
            rec.onstop = resolve;
            rec.start(500);
            tl.armed(md.mediaTime);
            armed = { k, mt: md.mediaTime };
            stopAt = now + 1200;
          } else {
            tl.frame(md.mediaTime, now, { task: null, target: null, instruction: null });
            if (now >= stopAt && rec.state === 'recording') rec.stop();
          }
          if (rec?.state !== 'inactive') v.requestVideoFrameCallback(onFrame);
        };
        v.requestVideoFrameCallback(onFrame);
      });
      const bytes = concatBytes(await Promise.all(chunks.map((c) => c.arrayBuffer())));
      const webm = webmFrameTimestamps(bytes).timestampsMs;
      const rows = tl.frames.length;
      const snap = tl.snapTo(webm);
      let s = '';
      for (let i = 0; i < bytes.length; i += 8192) s += String.fromCharCode(...bytes.subarray(i, i + 8192));
      return { armed, seen, webm, rows, snap, frames: tl.frames.map((f) => [f.i, f.media_time_ms]), b64: btoa(s) };
    }, FRAME_CODE);
    const file = path.join(dir, `rec${n}.webm`);
    writeFileSync(file, Buffer.from(r.b64, 'base64'));
    const decoded = JSON.parse(execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'python'), ['-c', `
import cv2, json, sys
cap = cv2.VideoCapture(sys.argv[1]); out = []
bits, block = ${FRAME_CODE.bits}, ${FRAME_CODE.block}
while True:
    ok, f = cap.read()
    if not ok: break
    g = cv2.cvtColor(f, cv2.COLOR_BGR2GRAY); h, w = g.shape; k = 0
    for b in range(bits):
        if g[h - block + 2:h - 2, w - bits * block + b * block + 2:w - bits * block + (b + 1) * block - 2].mean() > 128: k |= 1 << b
    out.append([round(cap.get(cv2.CAP_PROP_POS_MSEC), 3), k])
print(json.dumps(out))`, file], { encoding: 'utf8' }));
    results.push({ ...r, decoded });
  }
  const lines = [];
  let repeated = 0;
  for (const [n, r] of results.entries()) {
    const after = r.seen.filter((s) => s.mt > r.armed.mt);
    const firstCode = r.decoded[0][1];
    assert.deepEqual(r.webm, r.decoded.map((d) => d[0]), `recording ${n}: the page's WebM reader and OpenCV agree on every timestamp`);
    const f0 = r.seen.find((s) => s.k === firstCode);
    lines.push(`#${n}: armed on code ${r.armed.k}, first recorded ${firstCode} (next presented ${after[0].k}); ${r.decoded.length} frames; rows ${r.rows} -> ${r.snap.snapped} (frame0 ${r.snap.frame0}, max shift ${r.snap.maxAbsDeltaMs} ms)`);
    assert.equal(firstCode, after[0].k, `recording ${n}: frame 0 is the next frame presented after the armed one`);
    assert.equal(r.snap.frame0, 'presented+0');
    // every presented frame of the recording: WebM timestamp = (mediaTime - frame 0's) truncated to ms
    const byCode = new Map(r.decoded.map(([ms, k], j) => [k, { ms, j }]));
    // a clip frame the fake camera delivered twice (seen at the clip's loop point) is two camera
    // frames with one code: left out, counted
    const twice = new Set([...r.seen.map((x) => x.k), ...r.decoded.map((d) => d[1])].filter((k, i, all) => all.indexOf(k) !== i
      && (r.seen.filter((x) => x.k === k).length > 1 || r.decoded.filter((d) => d[1] === k).length > 1)));
    repeated += twice.size;
    let matched = 0;
    for (const s of after) {
      const d = byCode.get(s.k);
      if (twice.has(s.k)) continue;
      if (!d) continue; // presented after the recorder's last frame
      assert.equal(d.ms, Math.floor((s.mt - f0.mt) * 1000 + 1e-6), `recording ${n}, code ${s.k}`);
      matched += 1;
    }
    assert.ok(matched >= r.decoded.length - 3 - 2 * twice.size, `recording ${n}: ${matched} of ${r.decoded.length} frames presented`);
    // the rows after snapTo: each on its file frame (index and timestamp), as the codes say
    for (const [i, ms] of r.frames) assert.equal(ms, r.decoded[i][0], `recording ${n}: row i=${i}`);
    assert.ok(r.frames.length >= r.decoded.length - 3 - 2 * twice.size, `recording ${n}: ${r.frames.length} rows for ${r.decoded.length} frames`);
  }
  for (const l of lines) t.diagnostic(l);
  t.diagnostic(`clip frames delivered twice by the fake camera (left out): ${repeated}`);
  assert.deepEqual(errors, []);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});
