// What the package's tests share: the module, where the repository and ../shared are, the Python
// that gives the reference (the Python Solver), and the shared databases built with it.

import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, renameSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

import { loadPosefield } from '../src/index.js';

export const WEB = resolve(dirname(fileURLToPath(import.meta.url)), '..');
export const REPO = resolve(WEB, '..');
export const SHARED = resolve(REPO, '..', 'shared');
export const LIBRARY = join(SHARED, 'motion', 'bandai-namco');
export const CHARACTER = join(SHARED, 'motion', 'cmu-cc', '005_01.bvh');
export const WASM = join(WEB, 'dist', 'posefield.wasm');

/** The built module, or a failure saying how to build it (`make web`). */
export async function load() {
  if (!existsSync(WASM)) throw new Error(`${WASM} is missing: build it with \`make web\``);
  return loadPosefield(readFileSync(WASM));
}

/** `t.skip` when ../shared is absent, unless POSEFIELD_REQUIRE_SHARED=1 (CI), where it fails. */
export function sharedOrSkip(t) {
  if (existsSync(LIBRARY) && existsSync(CHARACTER)) return true;
  const why = `${LIBRARY} or ${CHARACTER} not found`;
  if (process.env.POSEFIELD_REQUIRE_SHARED === '1') throw new Error(`POSEFIELD_REQUIRE_SHARED=1 but ${why}`);
  t.skip(why);
  return false;
}

/** The repository's Python (.venv, where `make install` puts posefield), or $POSEFIELD_PYTHON. */
export function python() {
  const venv = join(REPO, '.venv', 'bin', 'python');
  return process.env.POSEFIELD_PYTHON ?? (existsSync(venv) ? venv : 'python3');
}

/** Runs web/test/python_solver.py with `args`; its printed JSON. */
export function pythonSolver(...args) {
  const out = execFileSync(python(), [join(WEB, 'test', 'python_solver.py'), ...args], { encoding: 'utf8', maxBuffer: 1 << 26 });
  return JSON.parse(out);
}

let built = null;

/** The shared databases (one.pfdb: the right hand; three.pfdb: both hands and the head), built
 * by the Python package from the shared library once a process, or once a run where
 * $POSEFIELD_WEB_DATABASES names a folder for them (`make test-web`: the test files share it). */
export function databases() {
  if (built) return built;
  const folder = process.env.POSEFIELD_WEB_DATABASES;
  const paths = (dir) => ({ one: join(dir, 'one.pfdb'), three: join(dir, 'three.pfdb') });
  if (folder && Object.values(paths(folder)).every(existsSync)) return (built = paths(folder));
  const made = pythonSolver('databases', mkdtempSync(join(folder ?? tmpdir(), 'building-')));
  if (!folder) return (built = made);
  mkdirSync(folder, { recursive: true });
  for (const [mode, path] of Object.entries(made)) renameSync(path, paths(folder)[mode]);
  return (built = paths(folder));
}
