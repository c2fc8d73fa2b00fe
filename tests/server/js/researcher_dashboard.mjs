// Drives the researcher page (/study/researcher) in headless Chromium: sign in, open a study, read
// the sessions table, see a new session appear by live refresh alone, change an exclusion
// threshold in the settings form, revoke a link, delete (withdraw) a session, show the pooled
// heatmaps, and save a screenshot. Only 127.0.0.1 is reachable.
//
//   node tests/server/js/researcher_dashboard.mjs BASE_URL RESEARCHER_TOKEN STUDY_NAME LINK_TOKEN SCREENSHOT.png
import { chromium } from 'playwright-core';

const [base, token, studyName, linkToken, shot] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const blocked = [];
const errors = [];
const out = { blocked, errors };
const rows = (page) => page.$$eval('#sessions tr[data-session]', (trs) => trs.map((tr) => ({
  id: Number(tr.dataset.session), excluded: tr.dataset.excluded === 'true',
  cells: [...tr.querySelectorAll('td')].map((td) => td.textContent),
})));
try {
  const context = await browser.newContext({ viewport: { width: 1500, height: 1000 } });
  await context.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (u.hostname === '127.0.0.1') return route.continue();
    blocked.push(u.href);
    return route.abort();
  });
  const page = await context.newPage();
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(`${base}/study/researcher`);
  await page.fill('#token', token);
  await page.click('#login-go');
  await page.click(`button.study:has-text("${studyName}")`);
  await page.waitForSelector('#sessions tr[data-session]');
  out.before = await rows(page);
  out.summary = await page.textContent('#sessions-summary');

  // live refresh: a participant starts a session and uploads; the table shows it without a click
  const api = context.request;
  const created = await (await api.post(`${base}/api/participant/sessions`, { data: {
    link_token: linkToken, consent: true, screen: { width_px: 1280, height_px: 720 }, url_params: { PROLIFIC_PID: 'live-1' },
  } })).json();
  const samples = Array.from({ length: 30 }, (_, i) => ({ t_ms: i * 33.3, x: 0.01 * i, y: 0, state: 'ok' }));
  await api.post(`${base}/api/participant/session/batches`, { data: { seq: 0, samples }, headers: { Authorization: `Bearer ${created.session_token}` } });
  const t0 = Date.now();
  await page.waitForFunction((n) => document.querySelectorAll('#sessions tr[data-session]').length === n, out.before.length + 1, { timeout: 15000 });
  out.liveMs = Date.now() - t0;
  out.afterLive = await rows(page);

  // pooled heatmaps over the included sessions
  await page.click('#heatmaps-go');
  await page.waitForFunction(() => [...document.querySelectorAll('#heatmaps img')].some((i) => i.complete && i.naturalWidth > 0));
  out.heatmaps = await page.$$eval('#heatmaps img', (imgs) => imgs.map((i) => [i.alt, i.naturalWidth, i.naturalHeight]));
  // withdrawal: delete the session excluded for its data loss (confirm with a reason)
  const victim = out.afterLive.find((r) => r.excluded && r.cells[11].includes('data loss')) ?? out.afterLive[0];
  out.deleted = victim.id;
  page.once('dialog', (d) => d.accept('participant withdrew (browser test)'));
  await page.click(`#sessions tr[data-session="${victim.id}"] button:has-text("delete")`);
  await page.waitForFunction((id) => !document.querySelector(`#sessions tr[data-session="${id}"]`), victim.id);
  await page.waitForSelector('#withdrawals-box:not([hidden]) #withdrawals td');
  out.withdrawals = await page.$$eval('#withdrawals tr', (trs) => trs.slice(1).map((tr) => [...tr.querySelectorAll('td')].map((td) => td.textContent)));
  out.afterDelete = await rows(page);

  await page.$eval('.scroll', (e) => { e.scrollLeft = 0; });
  await page.locator('#detail').screenshot({ path: shot });

  // settings: loosen the accuracy threshold of the exclusion rules, save, the flags follow
  await page.click('#settings summary');
  const acc = page.locator('fieldset', { hasText: 'Exclusion thresholds' }).locator('input[name="max_accuracy_deg"]');
  await acc.fill('30');
  await page.click('#settings-save');
  await page.waitForFunction(() => document.getElementById('message').textContent === 'Settings saved.');
  await page.waitForFunction((n) => document.querySelectorAll('#sessions tr[data-excluded="true"]').length < n,
    out.afterDelete.filter((r) => r.excluded).length, { timeout: 10000 });
  out.afterSettings = await rows(page);

  // links: revoke the first active one
  await page.click('details:has(#links) summary');
  const linkRow = page.locator('#links tr[data-link]').first();
  out.revokedLink = Number(await linkRow.getAttribute('data-link'));
  await linkRow.locator('button:has-text("revoke")').click();
  await page.waitForFunction((id) => document.querySelector(`#links tr[data-link="${id}"]`)?.textContent.includes('revoked'), out.revokedLink);

  out.done = true;
} catch (e) {
  out.error = String(e);
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
if (!out.done) process.exitCode = 1;
