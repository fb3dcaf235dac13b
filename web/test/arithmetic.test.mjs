// Why the module's figure-eights are not bit for bit the native ones: on wasm32 the core's
// transcendental functions come from Rust's own libm, natively from glibc. This measures, for
// each function the core calls, how often the two round differently over inputs in the ranges a
// solve uses (and that the difference is the last bit), so the note can say which ones differ.
// sqrt is no such function: it is one correctly rounded instruction on both.

import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { test } from 'node:test';

import { load, pythonSolver } from './helpers.mjs';

const FUNCTIONS = ['sin', 'cos', 'tan', 'asin', 'acos', 'atan', 'atan2', 'exp', 'ln', 'powf', 'hypot'];
const N = 20000;

/** Inputs for function `f`: angles, cosines, ratios and lengths as a solve makes them. */
function inputs(f, random) {
  const name = FUNCTIONS[f];
  const x = new Float64Array(N);
  const y = new Float64Array(N);
  for (let i = 0; i < N; i++) {
    const u = random();
    const v = random();
    x[i] = { asin: 2 * u - 1, acos: 2 * u - 1, exp: -20 * u, ln: 1e-6 + 100 * u, powf: 1e-3 + 10 * u }[name] ?? 8 * (u - 0.5);
    y[i] = name === 'powf' ? 3 * v - 1 : 8 * (v - 0.5);
  }
  return { x, y };
}

/** A seeded generator (mulberry32), so every run measures the same inputs. */
function mulberry32(seed) {
  return () => {
    seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** The difference of two doubles in units in the last place. */
function ulps(a, b) {
  const bits = new BigInt64Array(new Float64Array([a, b]).buffer);
  const d = bits[0] - bits[1];
  return Number(d < 0n ? -d : d);
}

test('the module\'s transcendental functions against glibc\'s: which round otherwise, by at most 1 ulp', async (t) => {
  const pf = await load();
  const abi = pf.abi;
  const random = mulberry32(7);
  const rows = [];
  const ours = [];
  FUNCTIONS.forEach((_, f) => {
    const { x, y } = inputs(f, random);
    const at = abi.layout({ x: 8 * N, y: 8 * N, out: 8 * N });
    abi.putF64(at.x, x);
    abi.putF64(at.y, y);
    assert.equal(abi.raw('posefield_wasm_math', f, at.x, at.y, at.out, N), 0);
    ours.push(abi.getF64(at.out, N));
    for (let i = 0; i < N; i++) rows.push(f, x[i], y[i]);
  });
  const folder = mkdtempSync(join(tmpdir(), 'posefield-web-math-'));
  writeFileSync(join(folder, 'in.f64'), new Float64Array(rows));
  pythonSolver('math', join(folder, 'in.f64'), join(folder, 'out.f64'));
  const glibc = new Float64Array(readFileSync(join(folder, 'out.f64')).buffer.slice(0));
  const summary = FUNCTIONS.map((name, f) => {
    let differ = 0;
    let worst = 0;
    for (let i = 0; i < N; i++) {
      const d = ulps(ours[f][i], glibc[f * N + i]);
      if (d > 0) differ++;
      worst = Math.max(worst, d);
    }
    return { name, differ, worst };
  });
  t.diagnostic(summary.map((s) => `${s.name}: ${s.differ} of ${N} differ (at most ${s.worst} ulp)`).join('; '));
  for (const s of summary) assert.ok(s.worst <= 1, `${s.name} differs by ${s.worst} ulp`);
  assert.ok(summary.some((s) => s.differ > 0), 'some function rounds otherwise: else the figure-eights would be bit for bit');
});
