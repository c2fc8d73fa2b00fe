// The jsPsych integration as a classic script (web/dist/jspsych-webeyetrack.js), loaded after
// jsPsych like jsPsych's own plugins: defines jsPsychExtensionWebEyeTrack, jsPsychWebEyeTrackInitCamera,
// jsPsychWebEyeTrackCalibrate and jsPsychWebEyeTrackValidate (integrations/jspsych.js). The asset kit
// (workers, models, wasm) is looked for next to this script unless the extension's `assetBase` says otherwise.

import { WebEyeTrackCalibratePlugin, WebEyeTrackExtension, WebEyeTrackInitCameraPlugin, WebEyeTrackValidatePlugin } from './jspsych.js';

const script = /** @type {HTMLScriptElement | null} */ (document.currentScript);
WebEyeTrackExtension.scriptBase = script?.src ? new URL('./', script.src).href : null;
Object.assign(globalThis, {
  jsPsychExtensionWebEyeTrack: WebEyeTrackExtension,
  jsPsychWebEyeTrackInitCamera: WebEyeTrackInitCameraPlugin,
  jsPsychWebEyeTrackCalibrate: WebEyeTrackCalibratePlugin,
  jsPsychWebEyeTrackValidate: WebEyeTrackValidatePlugin,
});
