// Researcher dashboard: studies and their settings, stimuli, participant links (create, list,
// revoke), the sessions table with quality figures and the exclusion flag (live refresh), pooled
// heatmaps over the included sessions, withdrawal (delete one session, audited), reports, exports.
// Every request carries the researcher token; plots and exports are fetched with it and shown or
// saved from blob URLs (the token never goes into a URL). Text from participants' browsers (panel
// ids, gaze source names) is only ever set as textContent.

const $ = (id) => document.getElementById(id);
let token = sessionStorage.getItem('wet-researcher') || '';
/** @type {{id: number, timer: any} | null} the study on screen and its live-refresh timer */
let current = null;
const REFRESH_MS = 5000;

function el(tag, props = {}, ...children) {
  const e = document.createElement(tag);
  const { dataset, ...rest } = props;
  Object.assign(e, rest);
  if (dataset) Object.assign(e.dataset, dataset);
  for (const c of children) if (c !== null && c !== undefined) e.append(c);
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

/** Run an action from a button; failures are shown in the page's message line. */
function act(fn) {
  return async () => {
    try { $('message').textContent = ''; await fn(); } catch (e) { $('message').textContent = e.message; }
  };
}

async function download(path, name) {
  const r = await api(path, { raw: true });
  const url = URL.createObjectURL(await r.blob());
  el('a', { href: url, download: name }).click();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

async function imageFrom(path, alt) {
  const r = await api(path, { raw: true });
  return el('img', { src: URL.createObjectURL(await r.blob()), alt, className: 'plot' });
}

const fmt = (v, digits = 2) => (v === null || v === undefined ? 'n/a' : Number(v).toFixed(digits));
const when = (iso) => (iso ? new Date(iso).toLocaleString(undefined, { dateStyle: 'short', timeStyle: 'short' }) : '');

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
    box.append(el('button', { className: 'study', textContent: `${s.name} (${s.n_sessions} sessions)`, onclick: act(() => showStudy(s.id)) }));
  }
}

// ------------------------------------------------------------------ study settings

/** One input per setting of a group (numbers, booleans, text, lists as comma-separated text). */
function settingsGroup(title, values) {
  const inputs = {};
  const rows = Object.entries(values).map(([k, v]) => {
    let input;
    if (typeof v === 'boolean') input = el('input', { type: 'checkbox', checked: v });
    else if (typeof v === 'number') input = el('input', { type: 'number', step: 'any', value: String(v) });
    else if (Array.isArray(v)) input = el('input', { value: v.join(', '), size: 50 });
    else input = el('input', { value: v ?? '', size: 50, placeholder: v === null ? 'none' : '' });
    input.dataset.kind = Array.isArray(v) ? 'list' : typeof v === 'boolean' ? 'bool' : typeof v === 'number' || k.startsWith('max_') || k.startsWith('min_') ? 'number' : 'text';
    input.name = k;
    inputs[k] = input;
    return el('tr', {}, el('th', { textContent: k.replaceAll('_', ' ') }), el('td', {}, input));
  });
  const read = () => Object.fromEntries(Object.entries(inputs).map(([k, i]) => {
    if (i.dataset.kind === 'bool') return [k, i.checked];
    if (i.dataset.kind === 'list') return [k, i.value.split(',').map((x) => x.trim()).filter(Boolean)];
    if (i.dataset.kind === 'number') return [k, i.value.trim() === '' ? null : Number(i.value)];
    return [k, i.value.trim() === '' ? null : i.value.trim()];
  }));
  return { node: el('fieldset', {}, el('legend', { textContent: title }), el('table', { className: 'settings' }, ...rows)), read };
}

function settingsSection(s) {
  const name = el('input', { value: s.name, size: 40, name: 'name' });
  const description = el('textarea', { value: s.description, rows: 2, cols: 60, name: 'description' });
  const consent = el('textarea', { value: s.consent_text, rows: 4, cols: 60, name: 'consent_text' });
  const groups = {
    screen: settingsGroup('Screen', s.screen),
    calibration: settingsGroup('Calibration and validation', s.calibration),
    recruitment: settingsGroup('Recruitment (panel URL parameters, {NAME} in the redirect URLs)', s.recruitment),
    exclusion: settingsGroup('Exclusion thresholds (empty = off)', s.exclusion),
  };
  const save = act(async () => {
    const body = { name: name.value, description: description.value, consent_text: consent.value };
    for (const [k, g] of Object.entries(groups)) body[k] = g.read();
    await api(`/api/studies/${s.id}`, { method: 'PATCH', json: body });
    $('message').textContent = 'Settings saved.';
    await listStudies();
    await refreshSessions(s.id);
  });
  const remove = act(async () => {
    if (!confirm(`Delete the study "${s.name}" with all its sessions and data? This cannot be undone.`)) return;
    await api(`/api/studies/${s.id}`, { method: 'DELETE' });
    stopLive();
    $('detail').replaceChildren();
    await listStudies();
  });
  return el('details', { id: 'settings' }, el('summary', { textContent: 'Study settings' }),
    el('p', {}, el('label', { textContent: 'Name ' }), name), el('p', {}, description), el('p', {}, consent),
    ...Object.values(groups).map((g) => g.node),
    el('p', {}, el('button', { id: 'settings-save', textContent: 'Save settings', onclick: save }),
      el('button', { className: 'danger', textContent: 'Delete study', onclick: remove })));
}

// ------------------------------------------------------------------ stimuli and links

function stimuliSection(s) {
  const list = el('table', {}, el('tr', {}, ...['#', 'name', 'kind', 'duration', ''].map((h) => el('th', { textContent: h }))));
  for (const st of s.stimuli) {
    list.append(el('tr', {}, el('td', { textContent: String(st.position) }), el('td', { textContent: st.name }),
      el('td', { textContent: st.kind === 'url' ? st.url : `image ${st.width_px}x${st.height_px}` }),
      el('td', { textContent: `${st.duration_ms} ms` }),
      el('td', {}, el('button', { className: 'secondary', textContent: 'remove', onclick: act(async () => {
        await api(`/api/studies/${s.id}/stimuli/${st.id}`, { method: 'DELETE' }); await showStudy(s.id);
      }) }))));
  }
  const nameIn = el('input', { placeholder: 'stimulus name', size: 16 });
  const urlIn = el('input', { placeholder: 'https://… image or page URL', size: 32 });
  const durIn = el('input', { type: 'number', value: 5000, min: 100, step: 100, title: 'duration, ms' });
  const fileIn = el('input', { type: 'file', accept: 'image/png,image/jpeg,image/webp' });
  return el('details', {}, el('summary', { textContent: `Stimuli (${s.stimuli.length})` }), list,
    el('p', {}, nameIn, urlIn, durIn, el('button', { textContent: 'Add URL', onclick: act(async () => {
      await api(`/api/studies/${s.id}/stimuli`, { method: 'POST', json: { name: nameIn.value, url: urlIn.value, duration_ms: Number(durIn.value) } });
      await showStudy(s.id);
    }) })),
    el('p', {}, fileIn, el('button', { textContent: 'Upload image', onclick: act(async () => {
      const f = new FormData();
      f.append('image', fileIn.files[0]);
      f.append('name', nameIn.value || fileIn.files[0].name);
      f.append('duration_ms', String(Number(durIn.value)));
      await api(`/api/studies/${s.id}/stimuli/upload`, { method: 'POST', form: f });
      await showStudy(s.id);
    }) })));
}

async function linksSection(id) {
  const out = el('pre', { id: 'new-links' });
  const table = el('table', { id: 'links' });
  const fill = async () => {
    const links = await api(`/api/studies/${id}/links`);
    table.replaceChildren(el('tr', {}, ...['id', 'label', 'sessions', 'created', 'state', ''].map((h) => el('th', { textContent: h }))));
    for (const l of links) {
      table.append(el('tr', { dataset: { link: String(l.id) } }, el('td', { textContent: String(l.id) }), el('td', { textContent: l.label }),
        el('td', { textContent: `${l.sessions_started} / ${l.max_sessions}` }), el('td', { textContent: when(l.created_at) }),
        el('td', { textContent: l.revoked ? 'revoked' : 'active' }),
        el('td', {}, l.revoked ? null : el('button', { className: 'secondary', textContent: 'revoke', onclick: act(async () => {
          await api(`/api/studies/${id}/links/${l.id}`, { method: 'DELETE' }); await fill();
        }) }))));
    }
  };
  await fill();
  const count = el('input', { type: 'number', value: 1, min: 1, max: 1000, title: 'how many links' });
  const maxS = el('input', { type: 'number', value: 1, min: 1, title: 'sessions per link' });
  const label = el('input', { placeholder: 'label (e.g. Prolific batch 1)', size: 24 });
  return el('details', {}, el('summary', { textContent: 'Participant links' }),
    el('p', {}, 'links ', count, ' sessions each ', maxS, ' ', label, el('button', { textContent: 'Create links', onclick: act(async () => {
      const links = await api(`/api/studies/${id}/links`, { method: 'POST', json: { count: Number(count.value), max_sessions: Number(maxS.value), label: label.value } });
      out.textContent = `Copy these now; they are not shown again. A panel's ids go before the #, e.g. Prolific: /study/?PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}#…\n${links.map((l) => l.url).join('\n')}`;
      await fill();
    }) })), out, table);
}

// ------------------------------------------------------------------ sessions dashboard

const SESSION_COLUMNS = ['id', 'status', 'started', 'gaze source', 'panel id', 'samples', 'accuracy °',
  'RMS-S2S °', 'SD °', 'data loss %', 'rate Hz', 'included', ''];

function sessionRow(studyId, x) {
  const panel = Object.entries(x.url_params).map(([k, v]) => `${k}=${v}`).join(' ');
  const flag = x.excluded ? el('td', { className: 'excluded', textContent: `excluded: ${x.exclusion_reasons.join('; ')}` })
    : el('td', { className: 'included', textContent: 'yes' });
  const cells = [x.id, x.status, when(x.started_at), x.gaze_source, panel, x.n_samples, fmt(x.accuracy_deg),
    fmt(x.precision_rms_s2s_deg), fmt(x.precision_sd_deg), fmt(x.data_loss_pct, 1), fmt(x.effective_sampling_rate_hz, 1)];
  return el('tr', { dataset: { session: String(x.id), excluded: String(x.excluded) } },
    ...cells.map((v) => el('td', { textContent: String(v) })), flag,
    el('td', {}, el('button', { className: 'secondary', textContent: 'report', onclick: act(() => showReport(x.id)) }),
      el('button', { className: 'danger', textContent: 'delete', title: 'participant withdrew: delete this session and its data', onclick: act(async () => {
        const reason = prompt(`Delete session ${x.id} and all its data (samples, markers, validation)? This is recorded in the withdrawal log. Reason:`, 'participant withdrew');
        if (reason === null) return;
        await api(`/api/sessions/${x.id}?reason=${encodeURIComponent(reason.slice(0, 500))}`, { method: 'DELETE' });
        $('message').textContent = `Session ${x.id} deleted.`;
        await refreshSessions(studyId);
      }) })));
}

async function refreshSessions(id) {
  if (!current || current.id !== id) return;
  const d = await api(`/api/studies/${id}/dashboard`);
  const table = $('sessions');
  if (!table) return;
  table.replaceChildren(el('tr', {}, ...SESSION_COLUMNS.map((h) => el('th', { textContent: h }))),
    ...d.sessions.map((x) => sessionRow(id, x)));
  const ex = d.exclusion;
  const rules = [ex.max_accuracy_deg !== null && `accuracy ≤ ${ex.max_accuracy_deg}°`, ex.max_precision_deg !== null && `precision ≤ ${ex.max_precision_deg}°`,
    ex.max_data_loss_pct !== null && `data loss ≤ ${ex.max_data_loss_pct}%`, ex.min_sampling_rate_hz !== null && `rate ≥ ${ex.min_sampling_rate_hz} Hz`,
    ex.require_validation && 'validated', ex.require_completed && 'completed'].filter(Boolean);
  $('sessions-summary').textContent = `${d.sessions.length} sessions, ${d.n_included} included (${rules.join(', ') || 'no thresholds'}).`;
  $('updated').textContent = `updated ${new Date().toLocaleTimeString()}`;
  const audit = $('withdrawals');
  audit.replaceChildren(el('tr', {}, ...['session', 'deleted', 'by', 'reason', 'samples deleted'].map((h) => el('th', { textContent: h }))),
    ...d.withdrawals.map((w) => el('tr', {}, ...[w.session_id, when(w.deleted_at), w.researcher_name, w.reason, w.n_samples]
      .map((v) => el('td', { textContent: String(v) })))));
  $('withdrawals-box').hidden = !d.withdrawals.length;
  return d;
}

async function showHeatmaps(s) {
  const box = $('heatmaps');
  box.replaceChildren();
  if (!s.stimuli.length) { box.append(el('p', { textContent: 'No stimuli.' })); return; }
  for (const st of s.stimuli) {
    box.append(el('figure', {}, await imageFrom(`/api/studies/${s.id}/plots/heatmap.png?stimulus_id=${st.id}`, `pooled heatmap of ${st.name}`),
      el('figcaption', { textContent: `${st.name}: included sessions pooled` })));
  }
}

function stopLive() {
  if (current?.timer) clearInterval(current.timer);
  current = null;
}

function startLive(id) {
  if (current?.timer) clearInterval(current.timer);
  current.timer = setInterval(() => {
    if (!$('live')?.checked || document.hidden) return;
    refreshSessions(id).catch((e) => { $('updated').textContent = `refresh failed (${e.message})`; });
  }, REFRESH_MS);
}

async function showStudy(id) {
  stopLive();
  current = { id, timer: null };
  const s = await api(`/api/studies/${id}`);
  const d = $('detail');
  const exportButtons = [['CSV samples', 'csv', 'samples'], ['CSV sessions', 'csv', 'sessions'], ['CSV markers', 'csv', 'markers'],
    ['CSV fixations', 'csv', 'fixations'], ['Parquet samples', 'parquet', 'samples'], ['Parquet sessions', 'parquet', 'sessions']]
    .map(([label, fmtName, table]) => el('button', { className: 'secondary', textContent: label,
      onclick: act(() => download(`/api/studies/${id}/export/${fmtName}?table=${table}`, `study-${id}_${table}.${fmtName}`)) }));
  d.replaceChildren(
    el('h2', { id: 'study-title', textContent: s.name }), el('p', { textContent: s.description }),
    settingsSection(s), stimuliSection(s), await linksSection(id),
    el('h3', { textContent: 'Sessions' }),
    el('p', {}, el('span', { id: 'sessions-summary' }), ' ',
      el('label', {}, el('input', { type: 'checkbox', id: 'live', checked: true }), ' live refresh'), ' ',
      el('span', { id: 'updated', className: 'note' }), ' ',
      el('button', { className: 'secondary', textContent: 'refresh now', onclick: act(() => refreshSessions(id)) })),
    el('div', { className: 'scroll' }, el('table', { id: 'sessions', className: 'sessions' })),
    el('p', {}, 'Export: ', ...exportButtons,
      el('button', { textContent: 'BIDS (zip)', onclick: act(() => download(`/api/studies/${id}/export/bids`, `study-${id}_bids.zip`)) })),
    el('div', { id: 'withdrawals-box', hidden: true }, el('h3', { textContent: 'Withdrawals (deleted sessions)' }), el('table', { id: 'withdrawals' })),
    el('h3', { textContent: 'Pooled heatmaps (included sessions)' }),
    el('p', {}, el('button', { id: 'heatmaps-go', textContent: 'Show pooled heatmaps', onclick: act(() => showHeatmaps(s)) })),
    el('div', { id: 'heatmaps', className: 'heatmaps' }),
    el('div', { id: 'report' }));
  await refreshSessions(id);
  startLive(id);
}

async function showReport(sid) {
  const r = await api(`/api/sessions/${sid}/report`);
  const box = $('report');
  const v = r.validation;
  box.replaceChildren(el('h3', { textContent: `Session ${sid}` }), el('table', {}, ...[
    ['samples', `${r.n_samples} (${r.n_valid_samples} with gaze)`], ['data loss', `${fmt(r.data_loss_pct, 1)} %`],
    ['effective sampling rate', `${fmt(r.effective_sampling_rate_hz, 1)} Hz`], ['duration', `${fmt(r.duration_s, 1)} s`],
    ['accuracy', v ? `${fmt(v.accuracy_deg)}° / ${fmt(v.accuracy_cm)} cm` : 'no validation'],
    ['precision (RMS-S2S)', v ? `${fmt(v.precision_rms_s2s_deg)}° / ${fmt(v.precision_rms_s2s_cm)} cm` : 'n/a'],
    ['precision (SD)', v ? `${fmt(v.precision_sd_deg)}° / ${fmt(v.precision_sd_cm)} cm` : 'n/a'],
    ['screen', v ? `${fmt(v.screen_width_cm, 1)} x ${fmt(v.screen_height_cm, 1)} cm${v.screen_size_assumed ? ' (assumed)' : ''} at ${fmt(v.viewing_distance_cm, 0)} cm` : 'n/a'],
  ].map(([k, val]) => el('tr', {}, el('th', { textContent: k }), el('td', { textContent: val })))),
  el('p', {}, el('button', { textContent: 'BIDS export', onclick: act(() => download(`/api/sessions/${sid}/export/bids`, `session-${sid}_bids.zip`)) }),
    el('button', { className: 'secondary', textContent: 'CSV samples', onclick: act(() => download(`/api/sessions/${sid}/export/csv`, `session-${sid}_samples.csv`)) })));
  for (const [name, url] of Object.entries(r.plots)) box.append(el('h4', { textContent: name }), await imageFrom(url, name));
}

$('login-go').onclick = () => { token = $('token').value.trim(); login(); };
$('logout').onclick = () => { sessionStorage.removeItem('wet-researcher'); location.reload(); };
$('new-create').onclick = act(async () => {
  const s = await api('/api/studies', { method: 'POST', json: { name: $('new-name').value, description: $('new-description').value, consent_text: $('new-consent').value } });
  await listStudies();
  await showStudy(s.id);
});
if (token) login();
