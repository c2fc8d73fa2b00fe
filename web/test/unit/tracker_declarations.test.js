// index.d.ts declares every tracker export of the library entry point.
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { test } from 'node:test';
import * as esbuild from 'esbuild';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..', '..');
const dts = readFileSync(path.join(root, 'web', 'src', 'index.d.ts'), 'utf8');
const modules = ['one_euro', 'fixation', 'sample', 'metrics', 'calibration', 'pipeline'];

test('index.d.ts (with the tracker section) is valid TypeScript', async () => {
  assert.equal((await esbuild.transform(dts, { loader: 'ts' })).code.trim(), '');
});

test('every tracker export re-exported by index.js is declared', async () => {
  const declared = new Set([...dts.matchAll(/^export declare (?:const|function|class) (\w+)/gm)].map((m) => m[1]));
  const index = readFileSync(path.join(root, 'web', 'src', 'index.js'), 'utf8');
  const reexported = [...index.matchAll(/export \{([^}]+)\} from '\.\/tracker\//g)].flatMap((m) => m[1].split(',').map((s) => s.trim()));
  assert.ok(reexported.includes('WebEyeTrack'));
  for (const name of reexported) assert.ok(declared.has(name), `${name} is not declared in index.d.ts`);
  for (const m of modules) {
    const mod = await import(`../../src/tracker/${m}.js`);
    for (const name of Object.keys(mod)) {
      if (reexported.includes(name)) assert.ok(declared.has(name));
    }
  }
});
