// The WebGazer drop-in as a classic script (web/dist/webgazer.js): `<script src=".../webgazer.js">`
// defines `window.webgazer` (integrations/webgazer.js). The asset kit (workers, models, wasm) is
// looked for next to this script; `data-webeyetrack-options` on the script tag (JSON) or
// `webgazer.params.webeyetrack` give WebEyeTrack.create() options (screen size, modelUrl, ...).

import { createWebgazer } from './webgazer.js';

const script = /** @type {HTMLScriptElement | null} */ (document.currentScript);
let options = {};
try {
  options = JSON.parse(script?.dataset.webeyetrackOptions || '{}');
} catch (err) {
  console.error('webgazer.js (WebEyeTrack): data-webeyetrack-options is not JSON', err);
}
const assetBase = script?.src ? new URL('./', script.src).href : null;
globalThis.webgazer = createWebgazer({ assetBase, options });
