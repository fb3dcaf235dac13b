// The module itself: it carries the whole C ABI (every function posefield.h declares) and the
// four functions of its own, needs no imports (no threads, no filesystem, no JavaScript glue
// generated), and is small enough for a web page: <= 1.5 MB, <= 600 KB gzipped.

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { test } from 'node:test';
import { gzipSync } from 'node:zlib';

import { REPO, WASM, load } from './helpers.mjs';

const HEADER = join(REPO, 'crates', 'posefield-ffi', 'include', 'posefield.h');
const OWN = ['posefield_wasm_alloc', 'posefield_wasm_free', 'posefield_wasm_init', 'posefield_wasm_panic_message', 'posefield_wasm_math'];

test('the module exports every function of the C header and its own, and imports nothing', async () => {
  await load();
  const module = new WebAssembly.Module(readFileSync(WASM));
  const exported = new Set(WebAssembly.Module.exports(module).filter((e) => e.kind === 'function').map((e) => e.name));
  const declared = [...readFileSync(HEADER, 'utf8').matchAll(/^(?:PosefieldStatus|const char \*) (posefield_\w+)\(/gm)].map((m) => m[1]);
  assert.ok(declared.length > 40, `${declared.length} functions found in the header`);
  assert.deepEqual(declared.filter((name) => !exported.has(name)), [], 'functions of the header the module lacks');
  assert.deepEqual(OWN.filter((name) => !exported.has(name)), []);
  assert.deepEqual(WebAssembly.Module.imports(module), []);
});

test('the module is at most 1.5 MB, 600 KB gzipped', (t) => {
  const bytes = readFileSync(WASM);
  const gzipped = gzipSync(bytes, { level: 9 }).length;
  t.diagnostic(`posefield.wasm: ${bytes.length} bytes, ${gzipped} gzipped`);
  assert.ok(bytes.length <= 1.5e6, `${bytes.length} bytes`);
  assert.ok(gzipped <= 600e3, `${gzipped} bytes gzipped`);
});
