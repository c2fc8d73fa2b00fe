// webeyetrack/jspsych's declarations (web/src/integrations/jspsych.d.ts) are valid TypeScript and
// declare every export of the module; the plugins' info follows jsPsych's PluginInfo shape.
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { test } from 'node:test';
import * as esbuild from 'esbuild';

// the module loads the tracker, whose landmark backends load @mediapipe/face_mesh (reads `navigator`)
globalThis.navigator ??= /** @type {any} */ ({ userAgent: 'node' });
const mod = await import('../../src/integrations/jspsych.js');
const dts = readFileSync(new URL('../../src/integrations/jspsych.d.ts', import.meta.url), 'utf8');

test('jspsych.d.ts is valid TypeScript and declares every export', async () => {
  const out = await esbuild.transform(dts, { loader: 'ts' });
  assert.equal(out.code.trim(), '');
  const declared = new Set([...dts.matchAll(/^export declare (?:const|function|class) (\w+)/gm)].map((m) => m[1]));
  assert.deepEqual(Object.keys(mod).filter((k) => !declared.has(k)), []);
});

test('extension and plugins carry jsPsych info with names, versions, parameters and data', () => {
  assert.equal(mod.WebEyeTrackExtension.info.name, 'webeyetrack');
  const names = [mod.WebEyeTrackInitCameraPlugin, mod.WebEyeTrackCalibratePlugin, mod.WebEyeTrackValidatePlugin].map((P) => {
    assert.equal(P.info.version, mod.VERSION);
    for (const [k, p] of Object.entries(P.info.parameters)) assert.ok(Number.isInteger(p.type) && 'default' in p, `${P.info.name}.${k}`);
    assert.ok(Object.keys(P.info.data).length > 0);
    return P.info.name;
  });
  assert.deepEqual(names, ['webeyetrack-init-camera', 'webeyetrack-calibrate', 'webeyetrack-validate']);
});
