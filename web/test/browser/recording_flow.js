// Shared by the recording browser tests: a researcher on `webeyetrack serve`, studies with the
// recording mode on or off, an init script that counts MediaRecorder constructions / start() calls
// and getUserMedia calls, and a driver that takes the participant page through a whole study
// (the pointer follows every dot; buttons are clicked as they appear).

import { execFileSync } from 'node:child_process';
import path from 'node:path';

import { REPO_ROOT } from './harness.js';

/** A researcher token on the server (webeyetrack admin create-researcher). */
export function createResearcher(server, name = 'recording-test') {
  const out = execFileSync(path.join(REPO_ROOT, '.venv', 'bin', 'webeyetrack'), ['admin', '--data-dir', server.dataDir, 'create-researcher', name], { encoding: 'utf8' });
  return out.trim().split('\n').pop().trim();
}

/** JSON API call with a bearer token; throws with the server's answer unless 2xx. */
export async function api(server, token, method, url, body) {
  const r = await fetch(`${server.url}${url}`, {
    method, headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' }, body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await r.text();
  if (!r.ok) throw new Error(`${method} ${url}: HTTP ${r.status} ${text.slice(0, 500)}`);
  return text ? JSON.parse(text) : null;
}

/**
 * Page init script: wraps MediaRecorder (constructions, start() calls) and getUserMedia (calls), in
 * window.__media = {recorders, starts, gum, log: [{what, t, step}]}; `step` is the page's active step then.
 */
export function installMediaSpy() {
  const media = { recorders: 0, starts: 0, gum: 0, log: [] };
  window.__media = media;
  const step = () => document.querySelector('.step.active')?.id ?? null;
  const Orig = window.MediaRecorder;
  if (Orig) {
    class Spy extends Orig {
      constructor(...args) {
        super(...args);
        media.recorders += 1;
        media.log.push({ what: 'MediaRecorder', t: performance.now(), step: step() });
      }

      start(...args) {
        media.starts += 1;
        media.log.push({ what: 'start', t: performance.now(), step: step() });
        return super.start(...args);
      }
    }
    window.MediaRecorder = Spy;
  }
  const gum = navigator.mediaDevices?.getUserMedia?.bind(navigator.mediaDevices);
  if (gum) {
    navigator.mediaDevices.getUserMedia = (...args) => {
      media.gum += 1;
      media.log.push({ what: 'getUserMedia', t: performance.now(), step: step() });
      return gum(...args);
    };
  }
}

/**
 * Take the participant page from the study consent to the end. `recording`: 'accept' | 'decline'
 * (answer of the recording consent step; it must appear) or null (it must not appear).
 * `beforeRecordingAnswer(page)`: called while the recording consent step waits for an answer;
 * `stopWhen(page)`: checked on every turn, the drive stops (unfinished) once it resolves true.
 * Resolves with {done, steps} (steps: the ids of the steps seen, in order).
 */
export async function driveParticipant(page, { recording = null, beforeRecordingAnswer = null, stopWhen = null, timeoutMs = 240000 } = {}) {
  const steps = [];
  const seen = async () => {
    const id = await page.evaluate(() => document.querySelector('.step.active')?.id ?? null);
    if (id && steps[steps.length - 1] !== id) steps.push(id);
    return id;
  };
  await page.waitForSelector('#step-consent.active', { timeout: 30000 });
  await page.click('#consent-yes');
  if (recording) {
    await page.waitForSelector('#step-recording-consent.active', { timeout: 10000 });
    await seen();
    if (beforeRecordingAnswer) await beforeRecordingAnswer(page);
    await page.click(recording === 'accept' ? '#recording-yes' : '#recording-no');
  }
  await page.waitForSelector('#camera-ok:not([disabled])', { timeout: 120000 });
  await seen();
  // a click the page did not take (the button moved as the preview resized under a busy machine)
  // is repeated while the camera step is still the one shown
  for (let tries = 0; ; tries += 1) {
    if (await page.evaluate(() => document.querySelector('.step.active')?.id === 'step-camera')) await page.click('#camera-ok');
    try { await page.waitForSelector('#step-screen.active', { timeout: 10000 }); break; } catch (e) { if (tries >= 3) throw e; }
  }
  await seen();
  await page.click('#screen-skip');
  const deadline = Date.now() + timeoutMs;
  let moves = 0;
  while (Date.now() < deadline) {
    const id = await seen();
    if (await page.evaluate(() => document.body.dataset.done === 'true')) return { done: true, steps };
    if (stopWhen && await stopWhen(page)) return { done: false, stopped: true, steps };
    if (id === 'step-error') throw new Error(`page error: ${await page.textContent('#error-text')}`);
    if (id === 'step-recording-consent') throw new Error('the recording consent step came back');
    const box = await page.evaluate(() => {
      const t = document.getElementById('target');
      if (!t.classList.contains('visible')) return null;
      const r = t.getBoundingClientRect();
      return { x: r.left + r.width / 2, y: r.top + r.height / 2 };
    });
    if (box) await page.mouse.move(box.x, box.y);
    else await page.mouse.move(300 + (moves % 7) * 10, 300);
    moves += 1;
    if (await page.isVisible('#instructions-go')) await page.click('#instructions-go');
    await page.waitForTimeout(15);
  }
  return { done: false, steps };
}
