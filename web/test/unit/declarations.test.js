// The hand-written type declarations parse and declare every export of the geometry core.

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import * as esbuild from 'esbuild';

import * as geometry from '../../src/geometry/index.js';
import * as landmarkResult from '../../src/landmark_result.js';
import { REPO_ROOT } from './golden.js';

const dts = readFileSync(path.join(REPO_ROOT, 'web', 'src', 'index.d.ts'), 'utf8');

test('index.d.ts is valid TypeScript', async () => {
  const out = await esbuild.transform(dts, { loader: 'ts' });
  assert.equal(out.code.trim(), '', 'a declaration file emits no code');
});

test('index.d.ts declares every runtime export', () => {
  const declared = new Set([...dts.matchAll(/^export declare (?:const|function|class) (\w+)/gm)].map((m) => m[1]));
  const missing = [...Object.keys(geometry), ...Object.keys(landmarkResult)].filter((name) => !declared.has(name));
  assert.deepEqual(missing, []);
});
