// Participant flow: consent -> camera check -> screen size (card match) -> calibration -> validation
// -> stimuli -> thank you.
// The link token comes in the URL #fragment (never sent to the server in a URL, so it is not in
// any access log); it is exchanged for a session token that can only append to this session.

import { loadGazeSource, sampleState, targetGrid } from './gaze_source.js';
import { CARD_HEIGHT_CM, CARD_WIDTH_CM, NOMINAL_PX_PER_CM, areaCm, pxPerCmFromCard } from './screen_size.js';
import { IndexedDBStore, MemoryStore, UploadQueue, backoffMs, httpSender } from './upload_queue.js';
import { askRecordingConsent, leftoverRecordings, recordingPace, recordingUnsupported, runRecordingTask, waitForRecordingUploads } from './recording_task.js';

const $ = (id) => document.getElementById(id);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function show(step) {
  document.querySelectorAll('.step').forEach((el) => el.classList.toggle('active', el.id === `step-${step}`));
}

function fail(message) {
  $('stage').hidden = true;
  $('error-text').textContent = message;
  show('error');
}

async function postJSON(url, body, token) {
  const headers = { 'Content-Type': 'application/json' };
  if (token) headers.Authorization = `Bearer ${token}`;
  const r = await fetch(url, { method: 'POST', headers, body: JSON.stringify(body) });
  if (!r.ok) {
    let detail = `HTTP ${r.status}`;
    try { const j = await r.json(); detail = typeof j.detail === 'string' ? j.detail : detail; } catch { /* keep */ }
    const err = new Error(detail);
    err.status = r.status;
    throw err;
  }
  return r.status === 204 ? null : r.json();
}

/**
 * Fetch the study's uploaded images once, at the start of the session, so that a network cut later
 * (or a server restart) cannot leave a stimulus blank: retried with backoff until they arrive.
 * @returns {Promise<Map<number, string>>} stimulus id -> blob URL (revoked after it was shown)
 */
async function preloadImages(stimuli, token) {
  const urls = new Map();
  for (const st of stimuli) {
    if (st.kind !== 'image') continue;
    for (let attempt = 0; ; attempt += 1) {
      try {
        const r = await fetch(`/api/participant/stimuli/${st.id}/image`, { headers: { Authorization: `Bearer ${token}` } });
        if (r.ok) { urls.set(st.id, URL.createObjectURL(await r.blob())); break; }
        if (r.status < 500 && r.status !== 429) throw new Error(`stimulus ${st.id}: HTTP ${r.status}`);
      } catch (err) {
        if (String(err.message).startsWith('stimulus ')) throw err; // refused: retrying cannot help
      }
      await sleep(backoffMs(attempt, 500, 15000));
    }
  }
  return urls;
}

/** A message on the instructions step, confirmed with its button (the step's own texts come back after). */
async function notice(title, text) {
  const t = $('instructions-title'), p = $('instructions-text');
  const saved = [t.textContent, p.textContent];
  t.textContent = title;
  p.textContent = text;
  show('instructions');
  await waitClick('instructions-go');
  [t.textContent, p.textContent] = saved;
}

function waitClick(id) { return new Promise((resolve) => $(id).addEventListener('click', resolve, { once: true })); }

/** Target display on the full-screen stage (TargetUI of the gaze-source contract). */
function targetUI(pointMs) {
  const dot = $('target');
  return {
    pointMs,
    async show({ x, y }) {
      $('stage').hidden = false;
      dot.style.left = `${(x + 0.5) * 100}%`;
      dot.style.top = `${(y + 0.5) * 100}%`;
      dot.classList.add('visible');
      await new Promise((r) => requestAnimationFrame(() => r()));
    },
    hide() { dot.classList.remove('visible'); },
  };
}

/** Card-match step: resolves to CSS px per cm, or null when the participant has no card. */
async function measureScreen() {
  show('screen');
  const slider = $('card-size');
  const outline = $('card-outline');
  slider.max = String(Math.max(Number(slider.min) + 1, Math.min(800, Math.floor(outline.parentElement.clientWidth || 800))));
  slider.value = String(Math.round(CARD_WIDTH_CM * NOMINAL_PX_PER_CM));
  const draw = () => {
    const w = Number(slider.value);
    outline.style.width = `${w}px`;
    outline.style.height = `${(w * CARD_HEIGHT_CM) / CARD_WIDTH_CM}px`;
    $('card-status').textContent = `${w} px wide`;
  };
  draw();
  slider.addEventListener('input', draw);
  const matched = await Promise.race([waitClick('screen-ok').then(() => true), waitClick('screen-skip').then(() => false)]);
  slider.removeEventListener('input', draw);
  if (!matched) return null;
  try { return pxPerCmFromCard(Number(slider.value)); } catch { return null; }
}

async function main() {
  const params = new URLSearchParams(location.search);
  const linkToken = location.hash.slice(1) || sessionStorage.getItem('wet-link') || '';
  if (location.hash) {
    sessionStorage.setItem('wet-link', linkToken);
    history.replaceState(null, '', location.pathname + location.search); // drop the token from the address bar
  }
  // Video recordings an earlier load of this page left unfinished (a reload or crash mid-upload)
  // are uploaded first, whether or not the page has a link now.
  const leftover = await leftoverRecordings();
  if (!linkToken && leftover.length) {
    show('thanks');
    if (await waitForRecordingUploads(leftover, (text) => { $('upload-status').textContent = text; })) {
      $('upload-status').textContent = 'The video recording is uploaded. You can close this page now.';
      document.body.dataset.done = 'true';
    }
    return;
  }
  if (!linkToken) return fail('This page needs a participant link from the researchers.');

  let study;
  try {
    study = await postJSON('/api/participant/study', { link_token: linkToken });
  } catch (e) {
    return fail(e.status === 404 ? 'This link is not valid (any more).' : `Could not load the study: ${e.message}`);
  }
  // A study whose stimuli all come from this server runs the page cross-origin isolated, so that the
  // tracker may use wasm threads (two landmark mesh threads): the server isolates the page only when
  // it asks (?isolate=1), since COEP would block a URL stimulus from elsewhere. The token goes along
  // in the #fragment, as it came.
  if (study.isolated_page && !globalThis.crossOriginIsolated && params.get('isolate') !== '1') {
    params.set('isolate', '1');
    location.replace(`${location.pathname}?${params}#${linkToken}`);
    return;
  }
  $('study-name').textContent = study.name;
  $('study-description').textContent = study.description;
  $('consent-text').textContent = study.consent_text;
  const recordingOn = study.recording?.enabled === true;
  if (recordingOn) {
    $('consent-video-note').textContent = 'Gaze coordinates, timing markers and data-quality figures are sent to the researchers. '
      + 'Camera images and video leave this device only if you also agree to the video recording you will be asked about next.';
  }
  show('consent');
  const agreed = await Promise.race([waitClick('consent-yes').then(() => true), waitClick('consent-no').then(() => false)]);
  if (!agreed) { sessionStorage.removeItem('wet-link'); return show('declined'); }
  // The recording's own consent, before the camera opens: declining leaves the study as it is.
  const pace = recordingPace(params);
  // A browser that cannot record is not asked for a consent it cannot use; the participant is told.
  const unsupported = recordingOn ? recordingUnsupported() : null;
  if (unsupported) await notice('No video recording', `This browser ${unsupported}, so the study goes on without the video recording.`);
  const recConsent = recordingOn && !unsupported ? await askRecordingConsent(study.recording, show, { pace }) : { accepted: false };

  // Camera check: the stream is shown locally and handed to the gaze source, never uploaded.
  show('camera');
  const pilot = params.get('source') === 'pointer';
  let stream = null;
  if (!pilot || recConsent.accepted) { // a pilot with the recording opens the camera for the video only
    try {
      stream = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480, facingMode: 'user' }, audio: false });
      $('camera-preview').srcObject = stream;
      const s = stream.getVideoTracks()[0].getSettings();
      $('camera-status').textContent = `Camera ready (${s.width}x${s.height}).`;
    } catch (e) {
      return fail(`The camera could not be opened (${e.name}). The study needs a webcam.`);
    }
  }
  if (pilot) {
    $('camera-status').textContent = `Pilot mode: the mouse pointer stands in for gaze${stream ? ' (the camera is used only for the video recording)' : ' (no camera used)'}.`;
  }
  const minW = study.screen.min_width_px;
  const minH = study.screen.min_height_px;
  const sizeOk = () => innerWidth >= minW && innerHeight >= minH;
  const updateSize = () => {
    $('screen-status').textContent = sizeOk() ? `Window ${innerWidth}x${innerHeight}: fine.`
      : `Please enlarge the window to at least ${minW}x${minH} (now ${innerWidth}x${innerHeight}).`;
    $('camera-ok').disabled = !sizeOk();
  };
  updateSize();
  addEventListener('resize', updateSize);
  await waitClick('camera-ok');
  removeEventListener('resize', updateSize);
  // Physical size (the click on the step's button is also the user gesture fullscreen needs)
  const pxPerCm = study.screen.measure_screen_size === false ? null : await measureScreen();
  if (study.screen.require_fullscreen && document.documentElement.requestFullscreen) {
    try { await document.documentElement.requestFullscreen(); } catch { /* allowed to refuse */ }
  }

  // measured after fullscreen: the stimulus window in cm (null: no card, the size stays assumed)
  const screenCm = pxPerCm ? areaCm(innerWidth, innerHeight, pxPerCm) : null;
  let source;
  try {
    // ?model=/path/ (same origin only) picks another BlazeGaze export, e.g. a test fixture
    const model = params.get('model');
    const modelUrl = model && /^\/[\w\-/.]*$/.test(model) && !model.includes('..') ? model : undefined;
    source = await loadGazeSource(pilot ? 'pointer' : 'tracker', { stream, modelUrl, tracker: screenCm ? { screen: screenCm } : {} });
  } catch (e) {
    return fail(e.message);
  }

  // Session + upload queue
  const track = stream?.getVideoTracks()[0]?.getSettings() ?? {};
  let created;
  try {
    created = await postJSON('/api/participant/sessions', {
      link_token: linkToken, consent: true, gaze_source: String(source.name || 'unknown').slice(0, 100),
      device: {
        user_agent: navigator.userAgent.slice(0, 500), platform: (navigator.platform || '').slice(0, 100),
        language: (navigator.language || '').slice(0, 50), hardware_concurrency: navigator.hardwareConcurrency ?? null,
        device_pixel_ratio: devicePixelRatio, camera_label: (stream?.getVideoTracks()[0]?.label ?? '').slice(0, 200),
        camera_width_px: track.width ?? null, camera_height_px: track.height ?? null,
        cross_origin_isolated: Boolean(globalThis.crossOriginIsolated),
      },
      screen: { width_px: innerWidth, height_px: innerHeight,
        ...(screenCm ? { width_cm: screenCm.widthCm, height_cm: screenCm.heightCm } : {}) },
      url_params: panelParams(params, study.url_params),
    });
  } catch (e) {
    return fail(e.status === 409 ? 'This link has already been used.' : `Could not start the session: ${e.message}`);
  }
  sessionStorage.removeItem('wet-link');
  const token = created.session_token;
  // Leaving early: the session is closed as aborted and the participant goes to the study's abort URL
  const leave = $('leave');
  leave.hidden = false;
  /** @type {AbortController | null} */
  let recordingAbort = null;
  /** @type {Promise<any> | null} */
  let recordingTask = null;
  leave.addEventListener('click', async () => {
    if (!confirm('Leave the study now? What was recorded so far is kept unless you ask the researchers to delete it.')) return;
    leave.disabled = true;
    if (recordingAbort) { // the video recording stops at once; what it recorded is sent for a few seconds
      recordingAbort.abort();
      const run = await Promise.race([recordingTask, sleep(3000)]);
      if (run?.upload) await Promise.race([run.upload.done(), sleep(5000)]).catch(() => {});
    }
    await queue.flush(5000).catch(() => {});
    await postJSON('/api/participant/session/finish', { status: 'aborted' }, token).catch(() => {});
    source.stop().catch(() => {});
    stream?.getTracks().forEach((t) => t.stop());
    if (document.fullscreenElement) document.exitFullscreen().catch(() => {});
    $('stage').hidden = true;
    show('declined');
    $('declined-text').textContent = 'You left the study. Thank you for your time.';
    goTo(created.abort_url);
  });
  const t0 = performance.now();
  const now = () => performance.now() - t0;
  let store;
  try { store = new IndexedDBStore(); await store.open(); } catch { store = new MemoryStore(); }
  const sessionKey = token.slice(-16);
  const queue = await new UploadQueue({
    session: sessionKey, store, send: httpSender('/api/participant/session/batches', token),
    onState: (s) => { $('queue-status').textContent = `uploaded ${s.acked}, waiting ${s.pending}${s.lastError ? ` (${s.lastError})` : ''}`; },
  }).init();
  queue.start();
  const images = preloadImages(created.stimuli, token);
  images.catch(() => {}); // awaited (and reported) before the stimuli
  const marker = (kind, extra = {}) => queue.addMarker({ t_ms: now(), kind, ...extra });
  source.onGaze((s) => {
    const t = s.t_ms - t0;
    if (t < 0) return;
    const ok = (v) => (Number.isFinite(v) ? Math.max(-2, Math.min(2, v)) : null);
    const num = (v, lim) => (Number.isFinite(v) && Math.abs(v) <= lim ? v : null);
    queue.addSample({ t_ms: t, x: ok(s.x), y: ok(s.y), state: sampleState(s), fixation_id: s.fixation_id ?? null,
      confidence: Number.isFinite(s.confidence) ? s.confidence : null,
      distance_cm: Number.isFinite(s.distance_cm) && s.distance_cm > 0 && s.distance_cm <= 300 ? s.distance_cm : null,
      head_yaw_deg: num(s.head_yaw_deg, 180), head_pitch_deg: num(s.head_pitch_deg, 180), head_roll_deg: num(s.head_roll_deg, 180),
      head_x_cm: num(s.head_x_cm, 1000), head_y_cm: num(s.head_y_cm, 1000), head_z_cm: num(s.head_z_cm, 1000) });
  });
  if (source.onFixation) {
    source.onFixation((f) => {
      const onset = f.onset_ms - t0;
      if (onset >= 0) queue.addFixation({ ...f, onset_ms: onset, x: Math.max(-2, Math.min(2, f.x)), y: Math.max(-2, Math.min(2, f.y)) });
    });
  }
  await source.start({ stream, video: $('camera-preview') });

  // Calibration + validation (re-calibrate once when the accuracy is worse than the study allows)
  const cal = study.calibration;
  const ui = targetUI(cal.point_duration_ms);
  for (let attempt = 0; attempt < 2; attempt += 1) {
    show('instructions');
    await waitClick('instructions-go');
    show('none'); // only the stage is visible while targets are shown
    if (source.calibrate) {
      marker('calibration_start');
      const result = await source.calibrate(targetGrid(cal.n_calibration_points), ui);
      marker('calibration_end');
      await postJSON('/api/participant/session/calibration', { points: result.points.slice(0, 50) }, token);
    }
    marker('validation_start');
    const quality = await source.validate(targetGrid(cal.n_validation_points), ui);
    marker('validation_end');
    $('stage').hidden = true;
    const summary = await postJSON('/api/participant/session/validation', quality, token);
    if (summary.accuracy_deg !== null && summary.accuracy_deg <= cal.max_accuracy_deg) break;
    $('instructions-title').textContent = 'Once more, please';
    $('instructions-text').textContent = 'The calibration was not accurate enough. Sit still, keep your face lit, and look at each dot again.';
  }

  // The consented recording task: dots while the webcam is recorded (its upload goes on meanwhile)
  let recordingRun = null;
  if (recConsent.accepted) {
    $('instructions-title').textContent = 'Video recording';
    $('instructions-text').textContent = 'Follow the dot with your eyes wherever it goes. Some steps first ask you to move your head: '
      + 'do so, stay there, and follow the dots.';
    show('instructions');
    await waitClick('instructions-go');
    show('none');
    const pxcm = pxPerCm ?? NOMINAL_PX_PER_CM;
    // a failure of the recording never ends the study: it goes on without (or with what was stored)
    recordingAbort = new AbortController();
    recordingTask = runRecordingTask({
      stream, recording: study.recording, consent: recConsent.consent, token, source, pace,
      // the stimulus window; a webcam centred 1 cm above the screen's top edge unless measured
      screen: { width_cm: innerWidth / pxcm, height_cm: innerHeight / pxcm, width_px: innerWidth, height_px: innerHeight, camera_offset_cm: [0, -1] },
      assumed: [...(pxPerCm ? [] : ['screen_size']), 'camera_offset'],
      onState: (st) => { $('queue-status').textContent = `video: ${st.sent}/${st.stored} part(s) sent${st.lastError ? ` (${st.lastError})` : ''}`; },
      signal: recordingAbort.signal,
    }).catch((err) => ({ skipped: `the recording failed: ${err.message}` }));
    const r = await recordingTask;
    if (recordingAbort.signal.aborted) return; // the participant left (the leave handler took over)
    recordingAbort = null;
    $('stage').hidden = true;
    $('target').classList.remove('visible');
    $('recording-instruction').hidden = true;
    if (r.skipped) {
      console.warn(`recording skipped: ${r.skipped}`);
      await notice('No video recording', `The video recording could not be made (${r.skipped}). The study goes on without it.`);
    } else recordingRun = r;
  }

  // Stimuli
  $('stage').hidden = false;
  const img = $('stimulus-image');
  const frame = $('stimulus-frame');
  let imageUrls;
  try { imageUrls = await images; } catch (err) { fail(`Could not load the study's images (${err.message}). Please tell the researchers.`); return; }
  for (const st of created.stimuli) {
    let blobUrl = null;
    if (st.kind === 'image') {
      blobUrl = imageUrls.get(st.id);
      img.src = blobUrl;
      await img.decode().catch(() => {});
      img.hidden = false;
    } else if (/\.(png|jpe?g|gif|webp|svg)(\?|$)/i.test(st.url)) {
      img.src = st.url;
      await img.decode().catch(() => {});
      img.hidden = false;
    } else {
      frame.src = st.url;
      frame.hidden = false;
    }
    marker('stimulus_onset', { stimulus_id: st.id, label: st.name.slice(0, 200) });
    await sleep(st.duration_ms);
    marker('stimulus_offset', { stimulus_id: st.id });
    img.hidden = true;
    frame.hidden = true;
    frame.removeAttribute('src');
    if (blobUrl) URL.revokeObjectURL(blobUrl);
  }
  $('stage').hidden = true;
  await source.stop();
  stream?.getTracks().forEach((t) => t.stop());
  if (document.fullscreenElement) document.exitFullscreen().catch(() => {});

  show('thanks');
  for (;;) {
    if (await queue.flush(10000)) break;
    $('upload-status').textContent = `Still uploading (${queue.pending} part(s) left, retrying)…`;
    if (queue.halted) break;
  }
  if (queue.halted) {
    $('upload-status').textContent = `The upload was refused (${queue.stats.lastError}). Please tell the researchers.`;
    return;
  }
  const videos = [...leftover, ...(recordingRun ? [recordingRun.upload] : [])];
  if (videos.length && !(await waitForRecordingUploads(videos, (text) => { $('upload-status').textContent = text; }))) return;
  await postJSON('/api/participant/session/finish', { status: 'completed' }, token).catch(() => {});
  await queue.stop();
  $('leave').hidden = true;
  $('upload-status').textContent = created.completion_url
    ? 'All data uploaded. Taking you back to the recruitment site…' : 'All data uploaded. You can close this page now.';
  document.body.dataset.done = 'true';
  goTo(created.completion_url);
}

/**
 * The recruitment-panel parameters of this page's URL that the study records (e.g. Prolific's
 * PROLIFIC_PID, STUDY_ID, SESSION_ID; MTurk's workerId, assignmentId, hitId); nothing else.
 * @param {URLSearchParams} params @param {string[]} names
 * @returns {Record<string, string>}
 */
function panelParams(params, names = []) {
  const out = {};
  for (const n of names) {
    const v = params.get(n);
    if (v !== null) out[n] = v.slice(0, 200);
  }
  return out;
}

/** Send the participant on to a completion/abort URL (http(s) only; the server builds it). */
function goTo(url) {
  if (!url || !/^https?:\/\//.test(url)) return;
  document.body.dataset.redirect = url;
  setTimeout(() => location.assign(url), 1500);
}

main().catch((e) => fail(`Unexpected error: ${e.message}`));
