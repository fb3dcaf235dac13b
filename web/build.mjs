// Builds the page (web/page) into one folder any static server can serve, by relative paths:
// index.html, main.js (three.js and the package bundled by esbuild; iwer in a chunk of its own,
// loaded only with ?xr=emulate) and posefield.wasm. Default folder: python/posefield/web, where
// `posefield demo --web` serves it from.
//
//   node web/build.mjs [OUT]

import { copyFileSync, existsSync, mkdirSync, rmSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

import { build } from 'esbuild';

const WEB = dirname(fileURLToPath(import.meta.url));
const OUT = resolve(process.argv[2] ?? join(WEB, '..', 'python', 'posefield', 'web'));
const WASM = join(WEB, 'dist', 'posefield.wasm');

if (!existsSync(WASM)) {
  console.error(`${WASM} is missing: build the module first (make web)`);
  process.exit(1);
}
rmSync(OUT, { recursive: true, force: true });
mkdirSync(OUT, { recursive: true });
await build({
  entryPoints: [join(WEB, 'page', 'main.js')],
  bundle: true,
  splitting: true,
  format: 'esm',
  target: 'es2022',
  minify: true,
  sourcemap: false,
  outdir: OUT,
  chunkNames: 'chunks/[name]-[hash]',
  external: ['node:*'],
  logLevel: 'warning',
});
copyFileSync(join(WEB, 'page', 'index.html'), join(OUT, 'index.html'));
copyFileSync(WASM, join(OUT, 'posefield.wasm'));
console.log(`the page: ${OUT}`);
