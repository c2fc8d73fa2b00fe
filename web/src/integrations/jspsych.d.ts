// Type declarations of webeyetrack/jspsych (web/dist/jspsych.js): the jsPsych 8 extension and plugins.
// Parameter and data descriptions in web/src/integrations/jspsych.js; usage in web/README.md.

import type { TrackerOptions, WebEyeTrack } from './webeyetrack.js';

export declare const VERSION: string;

export interface WebEyeTrackSampleData { t: number; x: number | null; y: number | null; state: 'ok' | 'blink' | 'noFace' | 'uncalibrated'; fixation: number | null }
export interface WebEyeTrackFixationData { id: number; t: number; duration: number; x: number; y: number; ongoing?: boolean }
export interface WebEyeTrackTargetBox { x: number; y: number; width: number; height: number; top: number; right: number; bottom: number; left: number }

export interface WebEyeTrackExtensionParams {
  /** WebEyeTrack.create() options (screen size in cm, ...) */
  options?: TrackerOptions;
  /** where the asset kit is (default: the classic script's folder) */
  assetBase?: string;
  /** send the data to a study-server session: true takes the participant link's token from the URL's #fragment */
  upload?: boolean | { linkToken?: string; apiBase?: string };
}

export declare class WebEyeTrackExtension {
  static info: { name: 'webeyetrack'; version: string; data: Record<string, unknown> };
  static scriptBase: string | null;
  constructor(jsPsych: unknown);
  /** the tracker once the camera plugin (or start()) has run */
  tracker: WebEyeTrack | null;
  calibrated: boolean;
  lastValidation: Record<string, unknown> | null;
  initialize(params?: WebEyeTrackExtensionParams): Promise<void>;
  start(): Promise<WebEyeTrack>;
  on_start(params?: { targets?: string[] }): void;
  on_load(): void;
  on_finish(): {
    webeyetrack_samples: WebEyeTrackSampleData[];
    webeyetrack_fixations: WebEyeTrackFixationData[];
    webeyetrack_targets: Record<string, WebEyeTrackTargetBox>;
    webeyetrack_viewport: { width: number; height: number };
  } | Record<string, never>;
  /** send what is left, finish the study-server session, stop the camera */
  finish(status?: 'completed' | 'aborted'): Promise<{ session: boolean; sent: { batches: number; samples: number; markers: number; fixations: number }; errors: string[]; completionUrl: string | null } | null>;
}

interface PluginClass {
  info: { name: string; version: string; parameters: Record<string, unknown>; data: Record<string, unknown> };
  new (jsPsych: unknown): { trial(display: HTMLElement, trial: Record<string, any>): Promise<void> };
}
export declare const WebEyeTrackInitCameraPlugin: PluginClass;
export declare const WebEyeTrackCalibratePlugin: PluginClass;
export declare const WebEyeTrackValidatePlugin: PluginClass;
