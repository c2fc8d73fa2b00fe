// The participant page with the REAL tracker library in Debian Chromium on the fake webcam
// (scripts/make_fake_webcam.py clip): consent -> camera -> tracker start -> calibration through
// addCalibrationSample -> validation -> stimuli -> upload -> thank-you. The gaze model is the
// tracker's TEST FIXTURE (random weights, tests/tracker/fixtures/test_model), so the gaze values
// mean nothing; what is checked is the whole chain. Only 127.0.0.1 is reachable.
//
//   node tests/server/js/participant_tracker_e2e.mjs URL CLIP.y4m
import { existsSync, readFileSync } from 'node:fs';
import path from 'node:path';

import { REPO_ROOT, launchBrowser } from '../../../web/test/browser/harness.js';

const [url, clip] = process.argv.slice(2);
const MODEL_DIR = path.join(REPO_ROOT, 'tests', 'tracker', 'fixtures', 'test_model');
const browser = await launchBrowser({ fakeVideo: clip });
const errors = [];
let result = {};
try {
  const page = await browser.context.newPage();
  await page.route((u) => u.pathname.startsWith('/__test_model__/'), (route) => {
    const rel = decodeURIComponent(new URL(route.request().url()).pathname.replace(/^\/__test_model__\//, ''));
    const file = path.join(MODEL_DIR, rel);
    if (!file.startsWith(MODEL_DIR) || !existsSync(file)) return route.fulfill({ status: 404, body: 'not found' });
    return route.fulfill({ body: readFileSync(file), contentType: file.endsWith('.json') ? 'application/json' : 'application/octet-stream' });
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('response', (r) => { if (r.status() >= 400) errors.push(`HTTP ${r.status()} ${new URL(r.url()).pathname}`); });
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(url);
  await page.click('#consent-yes');
  await page.waitForSelector('#camera-ok:not([disabled])', { timeout: 30000 });
  await page.click('#camera-ok');
  await page.click('#screen-skip'); // the card-match path is driven in participant_flow.mjs
  const deadline = Date.now() + 240000;
  let clicks = 0;
  while (Date.now() < deadline) {
    const st = await page.evaluate(() => ({
      done: document.body.dataset.done === 'true',
      error: document.getElementById('step-error').classList.contains('active') ? document.getElementById('error-text').textContent : null,
      go: document.getElementById('step-instructions').classList.contains('active'),
      queue: document.getElementById('queue-status').textContent,
    }));
    if (st.done) break;
    if (st.error) throw new Error(`page error: ${st.error}`);
    if (st.go) { await page.click('#instructions-go'); clicks += 1; }
    await page.waitForTimeout(250);
  }
  result = {
    done: await page.evaluate(() => document.body.dataset.done === 'true'),
    status: await page.textContent('#upload-status'), clicks,
  };
} finally {
  result.blocked = browser.blocked;
  result.errors = errors;
  console.log(JSON.stringify(result));
  await browser.close();
}
if (!result.done) process.exitCode = 1;
