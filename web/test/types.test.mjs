// The TypeScript declarations (src/index.d.ts) type-check a program using the package as the
// README does (test/usage.ts), under --strict.

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { test } from 'node:test';

import { WEB } from './helpers.mjs';

test('the declarations type-check the README\'s use of the package (tsc --strict)', () => {
  const tsc = join(WEB, 'node_modules', 'typescript', 'bin', 'tsc');
  const args = ['--noEmit', '--strict', '--target', 'es2022', '--module', 'nodenext', '--moduleResolution', 'nodenext',
    '--lib', 'es2022,dom', join(WEB, 'test', 'usage.ts')];
  let out = '';
  try {
    out = execFileSync(process.execPath, [tsc, ...args], { encoding: 'utf8' });
  } catch (e) {
    assert.fail(`tsc failed:\n${e.stdout}${e.stderr}`);
  }
  assert.equal(out, '');
});
