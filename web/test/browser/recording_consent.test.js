// The recording mode's consent in headless Chromium (issue #16): MediaRecorder and getUserMedia
// are wrapped by an init script that counts them.
//   1. A study without the recording task, on the real tracker with the camera running: the page
//      never constructs a MediaRecorder and never calls the recording API.
//   2. Recording enabled, pilot mode: while the recording consent waits for an answer, no
//      camera is open, no MediaRecorder exists and no recording was created; declining -> the
//      study runs to the end with no MediaRecorder ever and no recording on the server.
//   3. Accepting (pilot, fastest pace): the MediaRecorder is created only after the accept, one
//      recording arrives complete; the API refuses a recording whose consent hash is not the text's.

import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';

import { build } from '../../build.mjs';
import { launchBrowser, routeTestModel, startServer } from './harness.js';
import { api, createResearcher, driveParticipant, installMediaSpy } from './recording_flow.js';
import { sha256Text } from '../../public/study/recording_core.js';

let server, browser, researcher;
const CONSENT = 'I agree that a video of my face is recorded during the dot task and sent to the researchers.';
const CALIBRATION = { n_calibration_points: 5, n_validation_points: 4, point_duration_ms: 300, max_accuracy_deg: 30 };

before(async () => {
  await build();
  server = await startServer();
  researcher = createResearcher(server);
  browser = await launchBrowser(); // Chromium's own fake camera pattern
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

async function study(name, recording) {
  const s = await api(server, researcher, 'POST', '/api/studies', {
    name, consent_text: 'Consent for the test.', screen: { require_fullscreen: false, measure_screen_size: true }, calibration: CALIBRATION,
    ...(recording ? { recording } : {}),
  });
  const [link] = await api(server, researcher, 'POST', `/api/studies/${s.id}/links`, { count: 1 });
  return { study: s, link };
}

/** A page with the media spy, recording every request to the recording API. */
async function spiedPage() {
  const page = await browser.context.newPage();
  const errors = [];
  const recordingRequests = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => { if (r.url().includes('/recordings')) recordingRequests.push(`${r.method()} ${new URL(r.url()).pathname}`); });
  await page.addInitScript(installMediaSpy);
  return { page, errors, recordingRequests };
}

test('without the recording task the participant page never starts MediaRecorder (tracker, camera on)', { timeout: 300000 }, async () => {
  const { study: s, link } = await study('No recording', null);
  assert.equal(s.recording.enabled, false, 'recording is off by default');
  const { page, errors, recordingRequests } = await spiedPage();
  await routeTestModel(page);
  await page.goto(`${server.url}/study/?model=/__test_model__/#${link.token}`);
  const { done, steps } = await driveParticipant(page, { recording: null });
  const media = await page.evaluate(() => window.__media);
  assert.ok(done, `flow did not finish: ${steps.join(' > ')}`);
  assert.ok(!steps.includes('step-recording-consent'), steps.join(' > '));
  assert.equal(media.gum, 1, 'the camera was opened (for the tracker)');
  assert.equal(media.recorders, 0, JSON.stringify(media.log));
  assert.equal(media.starts, 0);
  assert.deepEqual(recordingRequests, []);
  assert.deepEqual(await api(server, researcher, 'GET', `/api/studies/${s.id}/recordings`), []);
  assert.deepEqual(errors, []);
  assert.deepEqual(browser.blocked, []);
  await page.close();
});

test('recording enabled: nothing starts before the recording consent is answered; decline -> no MediaRecorder ever', { timeout: 180000 }, async () => {
  const { study: s, link } = await study('Recording, declined', { enabled: true, consent_text: CONSENT, tasks: ['grid'] });
  const { page, errors, recordingRequests } = await spiedPage();
  await page.goto(`${server.url}/study/?source=pointer#${link.token}`);
  let waiting = null;
  const { done, steps } = await driveParticipant(page, {
    recording: 'decline',
    beforeRecordingAnswer: async (p) => {
      await p.waitForTimeout(1500); // give anything that would start early the time to do so
      waiting = await p.evaluate(() => ({
        media: window.__media, text: document.getElementById('recording-consent-text').textContent,
        active: document.querySelector('.step.active').id, stageHidden: document.getElementById('stage').hidden,
      }));
    },
  });
  assert.equal(waiting.text, CONSENT, 'the study\'s recording consent text is shown');
  assert.equal(waiting.active, 'step-recording-consent');
  assert.equal(waiting.stageHidden, true);
  assert.deepEqual([waiting.media.gum, waiting.media.recorders, waiting.media.starts], [0, 0, 0], 'no camera, no recorder before the answer');
  assert.ok(done, `flow did not finish: ${steps.join(' > ')}`);
  // the recording consent comes right after the study's consent, before the camera step
  assert.deepEqual(steps.slice(0, 2), ['step-recording-consent', 'step-camera']);
  const media = await page.evaluate(() => window.__media);
  assert.deepEqual([media.gum, media.recorders, media.starts], [0, 0, 0], JSON.stringify(media.log));
  assert.deepEqual(recordingRequests, []);
  assert.deepEqual(await api(server, researcher, 'GET', `/api/studies/${s.id}/recordings`), []);
  const [sess] = await api(server, researcher, 'GET', `/api/studies/${s.id}/sessions`);
  assert.equal(sess.status, 'completed', 'declining the video leaves the session as it was');
  assert.deepEqual(errors, []);
  await page.close();
});

test('recording accepted: the recorder starts only after the accept; the API refuses a consent that is not the study\'s text', { timeout: 180000 }, async () => {
  const { study: s, link } = await study('Recording, accepted', { enabled: true, consent_text: CONSENT, tasks: ['grid'] });
  const pub = await (await fetch(`${server.url}/api/participant/study`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ link_token: link.token }) })).json();
  assert.deepEqual(pub.recording, { enabled: true, consent_text: CONSENT, tasks: ['grid'] });
  const { page, errors, recordingRequests } = await spiedPage();
  await page.goto(`${server.url}/study/?source=pointer&rec_pace=0.1#${link.token}`);
  let atConsent = null;
  const { done, steps } = await driveParticipant(page, { recording: 'accept', beforeRecordingAnswer: async (p) => { atConsent = await p.evaluate(() => ({ ...window.__media, t: performance.now() })); } });
  assert.ok(done, `flow did not finish: ${steps.join(' > ')}`);
  const media = await page.evaluate(() => window.__media);
  assert.deepEqual([atConsent.gum, atConsent.recorders], [0, 0]);
  assert.equal(media.recorders, 1);
  assert.equal(media.starts, 1);
  assert.ok(media.log.every((e) => e.t > atConsent.t), JSON.stringify(media.log));
  assert.ok(recordingRequests.length >= 3 && recordingRequests[0] === 'POST /api/participant/session/recordings', recordingRequests.join(', '));
  const recs = await api(server, researcher, 'GET', `/api/studies/${s.id}/recordings`);
  assert.equal(recs.length, 1);
  assert.equal(recs[0].complete, true);
  assert.ok(recs[0].bytes > 1000, JSON.stringify(recs[0]));
  assert.deepEqual(errors, []);
  await page.close();

  // The API itself: a session of this study, a recording with another text's hash -> 403; the right one -> 201
  const [link2] = await api(server, researcher, 'POST', `/api/studies/${s.id}/links`, { count: 1 });
  const sess = await (await fetch(`${server.url}/api/participant/sessions`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ link_token: link2.token, consent: true, gaze_source: 'test', device: {}, screen: { width_px: 1000, height_px: 800 } }),
  })).json();
  assert.ok(sess.session_token, JSON.stringify(sess));
  const create = async (text, accepted = true) => fetch(`${server.url}/api/participant/session/recordings`, {
    method: 'POST', headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${sess.session_token}` },
    body: JSON.stringify({
      uid: `consent-check-${text.length}-${accepted}`, consent: { text_sha256: await sha256Text(text), accepted, accepted_at_ms: Date.now() }, mime_type: 'video/webm;codecs=vp8',
      screen: { width_cm: 30, height_cm: 20, width_px: 1000, height_px: 800, camera_offset_cm: [0, -1] }, device: {},
    }),
  });
  assert.equal((await create(`${CONSENT} `)).status, 403, 'a text that differs by one space');
  assert.equal((await create(CONSENT, false)).status, 403, 'not accepted');
  assert.equal((await create(CONSENT)).status, 201);
});
