// The participant page and cross-origin isolation, on the server's default (`--cross-origin-isolation
// auto`): a study whose stimuli all come from this server reloads the page isolated (?isolate=1, the
// link token carried along in the #fragment, the panel's URL parameters kept), so that the tracker
// may run wasm threads, and the session says the page was isolated; a study with a URL stimulus
// from elsewhere stays as it was, since COEP would block that stimulus.

import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, startServer } from './harness.js';
import { api, createResearcher, driveParticipant } from './recording_flow.js';

let server, browser, researcher;

before(async () => {
  await build();
  server = await startServer();
  researcher = createResearcher(server);
  browser = await launchBrowser();
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function study(name, urlStimulus) {
  const s = await api(server, researcher, 'POST', '/api/studies', {
    name, consent_text: 'Consent for the test.', screen: { require_fullscreen: false },
    calibration: { n_calibration_points: 5, n_validation_points: 4, point_duration_ms: 300, max_accuracy_deg: 30 },
    recruitment: { url_params: ['PROLIFIC_PID'] },
  });
  if (urlStimulus) await api(server, researcher, 'POST', `/api/studies/${s.id}/stimuli`, { name: 'elsewhere', url: 'https://example.org/', duration_ms: 300 });
  const [link] = await api(server, researcher, 'POST', `/api/studies/${s.id}/links`, { count: 1 });
  return { study: s, link };
}

const pageState = (page) => page.evaluate(() => ({
  isolated: globalThis.crossOriginIsolated, search: location.search, hash: location.hash, name: document.getElementById('study-name').textContent,
}));

test('a study with only its own stimuli runs the participant page isolated; the session records it', { timeout: 240000 }, async () => {
  const { study: s, link } = await study('Isolated study', false);
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${server.url}/study/?source=pointer&PROLIFIC_PID=p-17#${link.token}`);
  await page.waitForSelector('#step-consent.active', { timeout: 30000 });
  const st = await pageState(page);
  assert.equal(st.isolated, true, JSON.stringify(st));
  const q = new URLSearchParams(st.search);
  assert.equal(q.get('isolate'), '1');
  assert.equal(q.get('source'), 'pointer');
  assert.equal(q.get('PROLIFIC_PID'), 'p-17');
  assert.equal(st.hash, '', 'the token is dropped from the address bar after the reload too');
  assert.equal(st.name, 'Isolated study');
  const { done, steps } = await driveParticipant(page, { recording: null, timeoutMs: 150000 });
  assert.ok(done, `flow did not finish: ${steps.join(' > ')}`);
  const [sess] = await api(server, researcher, 'GET', `/api/studies/${s.id}/sessions`);
  assert.equal(sess.device.cross_origin_isolated, true);
  assert.equal(sess.url_params.PROLIFIC_PID, 'p-17');
  assert.deepEqual(errors, []);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});

test('a study with a URL stimulus from elsewhere keeps the page out of isolation', { timeout: 60000 }, async () => {
  const { link } = await study('Study with a web page', true);
  const page = await browser.context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${server.url}/study/?source=pointer#${link.token}`);
  await page.waitForSelector('#step-consent.active', { timeout: 30000 });
  const st = await pageState(page);
  assert.equal(st.isolated, false, JSON.stringify(st));
  assert.equal(new URLSearchParams(st.search).get('isolate'), null);
  assert.equal(st.name, 'Study with a web page');
  assert.deepEqual(errors, []);
  await page.close();
});
