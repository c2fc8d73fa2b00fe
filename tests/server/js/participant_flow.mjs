// Drives the participant page through a whole study in headless Chromium, in pilot mode
// (?source=pointer: the mouse stands in for gaze, since the tracker library is not built yet).
// The mouse follows each calibration/validation dot at a known offset, so the server's accuracy
// figure can be checked. Only 127.0.0.1 is reachable (every other request is aborted and counted).
//
// The screen-size step is answered by setting the card outline to CARD_PX wide (0: "no card").
//
//   node tests/server/js/participant_flow.mjs URL OFFSET_PX [CARD_PX]
import { chromium } from 'playwright-core';

const [url, offsetArg, cardArg] = process.argv.slice(2);
const offset = Number(offsetArg ?? 0);
const cardPx = Number(cardArg ?? 0);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const blocked = [];
const errors = [];
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 720 } });
  await context.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (u.hostname === '127.0.0.1') return route.continue();
    blocked.push(u.href);
    return route.abort();
  });
  const page = await context.newPage();
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(url);
  await page.click('#consent-yes');
  await page.click('#camera-ok');
  await page.waitForSelector('#step-screen.active');
  if (cardPx > 0) {
    await page.fill('#card-size', String(cardPx)); // a range input: sets the value, fires input
    const shown = await page.evaluate(() => document.getElementById('card-outline').getBoundingClientRect().width);
    if (Math.abs(shown - cardPx) > 0.5) throw new Error(`card outline is ${shown} px wide, slider says ${cardPx}`);
    await page.click('#screen-ok');
  } else {
    await page.click('#screen-skip');
  }
  await page.click('#instructions-go');
  const deadline = Date.now() + 60000;
  let moves = 0;
  while (Date.now() < deadline) {
    if (await page.evaluate(() => document.body.dataset.done === 'true')) break;
    const err = await page.evaluate(() => document.getElementById('step-error').classList.contains('active')
      && document.getElementById('error-text').textContent);
    if (err) throw new Error(`page error: ${err}`);
    const box = await page.evaluate(() => {
      const t = document.getElementById('target');
      if (!t.classList.contains('visible')) return null;
      const r = t.getBoundingClientRect();
      return { x: r.left + r.width / 2, y: r.top + r.height / 2 };
    });
    if (box) { await page.mouse.move(box.x + offset, box.y); moves += 1; } else {
      await page.mouse.move(640 + (moves % 7) * 10, 360); moves += 1; // look around the stimulus
    }
    if (await page.isVisible('#instructions-go')) await page.click('#instructions-go');
    await page.waitForTimeout(10);
  }
  const done = await page.evaluate(() => document.body.dataset.done === 'true');
  const status = await page.textContent('#upload-status');
  // a study with a completion URL sends the participant on to it
  const redirect = await page.evaluate(() => document.body.dataset.redirect ?? null);
  let landed = null;
  if (redirect) {
    await page.waitForURL(redirect, { timeout: 10000 });
    landed = page.url();
  }
  console.log(JSON.stringify({ done, status, blocked, errors, moves, redirect, landed }));
  if (!done) process.exitCode = 1;
} finally {
  await browser.close();
}
