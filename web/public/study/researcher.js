// Researcher dashboard: studies, stimuli, participant links, sessions, quality reports, exports.
// Every request carries the researcher token; plots and exports are fetched with it and shown or
// saved from blob URLs (the token never goes into a URL).

const $ = (id) => document.getElementById(id);
let token = sessionStorage.getItem('wet-researcher') || '';

function el(tag, props = {}, ...children) {
  const e = document.createElement(tag);
  Object.assign(e, props);
  for (const c of children) e.append(c);
  return e;
}

async function api(path, { method = 'GET', json, form, raw = false } = {}) {
  const headers = { Authorization: `Bearer ${token}` };
  let body;
  if (json !== undefined) { headers['Content-Type'] = 'application/json'; body = JSON.stringify(json); }
  if (form) body = form;
  const r = await fetch(path, { method, headers, body });
  if (!r.ok) {
    let msg = `HTTP ${r.status}`;
    try { const j = await r.json(); msg += `: ${typeof j.detail === 'string' ? j.detail : JSON.stringify(j.detail)}`; } catch { /* keep */ }
    throw new Error(msg);
  }
  if (raw) return r;
  return r.status === 204 ? null : r.json();
}

async function download(path, name) {
  const r = await api(path, { raw: true });
  const url = URL.createObjectURL(await r.blob());
  el('a', { href: url, download: name }).click();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

async function login() {
  try {
    const me = await api('/api/researchers/me');
    sessionStorage.setItem('wet-researcher', token);
    $('who').textContent = me.name;
    $('login').hidden = true;
    $('dash').hidden = false;
    await listStudies();
  } catch (e) {
    $('login-error').textContent = `Sign-in failed (${e.message}).`;
  }
}

async function listStudies() {
  const studies = await api('/api/studies');
  const box = $('studies');
  box.replaceChildren();
  if (!studies.length) box.append(el('p', { textContent: 'No studies yet.' }));
  for (const s of studies) {
    box.append(el('p', {}, el('button', { textContent: `${s.name} (${s.n_sessions} sessions)`, onclick: () => showStudy(s.id) })));
  }
}

async function showStudy(id) {
  const s = await api(`/api/studies/${id}`);
  const d = $('detail');
  d.replaceChildren(el('h2', { textContent: s.name }), el('p', { textContent: s.description }));
  const stimList = el('ul');
  for (const st of s.stimuli) stimList.append(el('li', { textContent: `${st.position}: ${st.name} (${st.kind}${st.url ? ` ${st.url}` : ''}, ${st.duration_ms} ms)` }));
  const urlIn = el('input', { placeholder: 'https://… image or page URL', size: 40 });
  const nameIn = el('input', { placeholder: 'stimulus name', size: 20 });
  const fileIn = el('input', { type: 'file', accept: 'image/png,image/jpeg,image/webp' });
  d.append(el('h3', { textContent: 'Stimuli' }), stimList, el('p', {}, nameIn, urlIn,
    el('button', { textContent: 'Add URL', onclick: async () => { await api(`/api/studies/${id}/stimuli`, { method: 'POST', json: { name: nameIn.value, url: urlIn.value } }); showStudy(id); } }),
    fileIn, el('button', { textContent: 'Upload image', onclick: async () => {
      const f = new FormData(); f.append('image', fileIn.files[0]); f.append('name', nameIn.value || fileIn.files[0].name);
      await api(`/api/studies/${id}/stimuli/upload`, { method: 'POST', form: f }); showStudy(id);
    } })));
  const linkOut = el('pre');
  const count = el('input', { type: 'number', value: 1, min: 1, max: 1000 });
  d.append(el('h3', { textContent: 'Participant links' }), el('p', {}, count, el('button', { textContent: 'Create links', onclick: async () => {
    const links = await api(`/api/studies/${id}/links`, { method: 'POST', json: { count: Number(count.value) } });
    linkOut.textContent = `Copy these now; they are not shown again:\n${links.map((l) => l.url).join('\n')}`;
  } })), linkOut);
  d.append(el('h3', { textContent: 'Sessions' }), el('p', {},
    el('button', { textContent: 'Export CSV', onclick: () => download(`/api/studies/${id}/export/csv`, `study-${id}.csv`) }),
    el('button', { textContent: 'Export Parquet', onclick: () => download(`/api/studies/${id}/export/parquet`, `study-${id}.parquet`) }),
    el('button', { textContent: 'Export BIDS', onclick: () => download(`/api/studies/${id}/export/bids`, `study-${id}_bids.zip`) })));
  const sessions = await api(`/api/studies/${id}/sessions`);
  const table = el('table', {}, el('tr', {}, ...['id', 'status', 'gaze source', 'samples', 'started', ''].map((h) => el('th', { textContent: h }))));
  for (const x of sessions) {
    table.append(el('tr', {}, ...[x.id, x.status, x.gaze_source, x.n_samples, x.started_at].map((v) => el('td', { textContent: String(v) })),
      el('td', {}, el('button', { textContent: 'report', onclick: () => showReport(x.id) }))));
  }
  d.append(table, el('div', { id: 'report' }));
}

const fmt = (v, digits = 2) => (v === null || v === undefined ? 'n/a' : Number(v).toFixed(digits));

async function showReport(sid) {
  const r = await api(`/api/sessions/${sid}/report`);
  const box = $('report');
  const v = r.validation;
  box.replaceChildren(el('h3', { textContent: `Session ${sid}` }), el('table', {}, ...[
    ['samples', `${r.n_samples} (${r.n_valid_samples} with gaze)`], ['data loss', `${fmt(r.data_loss_pct, 1)} %`],
    ['effective sampling rate', `${fmt(r.effective_sampling_rate_hz, 1)} Hz`], ['duration', `${fmt(r.duration_s, 1)} s`],
    ['accuracy', v ? `${fmt(v.accuracy_deg)}° / ${fmt(v.accuracy_cm)} cm` : 'no validation'],
    ['precision (RMS-S2S)', v ? `${fmt(v.precision_rms_s2s_deg)}° / ${fmt(v.precision_rms_s2s_cm)} cm` : 'n/a'],
    ['screen', v ? `${fmt(v.screen_width_cm, 1)} x ${fmt(v.screen_height_cm, 1)} cm${v.screen_size_assumed ? ' (assumed)' : ''} at ${fmt(v.viewing_distance_cm, 0)} cm` : 'n/a'],
  ].map(([k, val]) => el('tr', {}, el('th', { textContent: k }), el('td', { textContent: val })))),
  el('p', {}, el('button', { textContent: 'BIDS export', onclick: () => download(`/api/sessions/${sid}/export/bids`, `session-${sid}_bids.zip`) })));
  for (const [name, url] of Object.entries(r.plots)) {
    const res = await api(url, { raw: true });
    box.append(el('h4', { textContent: name }), el('img', { src: URL.createObjectURL(await res.blob()), style: 'max-width:100%' }));
  }
}

$('login-go').onclick = () => { token = $('token').value.trim(); login(); };
$('logout').onclick = () => { sessionStorage.removeItem('wet-researcher'); location.reload(); };
$('new-create').onclick = async () => {
  await api('/api/studies', { method: 'POST', json: { name: $('new-name').value, description: $('new-description').value, consent_text: $('new-consent').value } });
  listStudies();
};
if (token) login();
