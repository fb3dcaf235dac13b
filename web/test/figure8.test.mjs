// The figure-eight of tests/test_ffi.py through the WebAssembly module: a database built from the
// shared Bandai-Namco library, a shared CMU take's Character Creator rig read from its BVH text,
// one effector, and three in full body with the free root; the Python Solver replays the same
// targets (web/test/python_solver.py) and must give the same numbers: every bit, or within
// 1e-9 cm where Rust's libm on wasm32 rounds a transcendental function otherwise than glibc.

import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { test } from 'node:test';

import { CHARACTER, databases, load, pythonSolver, sharedOrSkip } from './helpers.mjs';

const MODES = {
  one: {},
  three: { effectors: ['right_hand', 'left_hand', 'head'], full_body: true, free_root: true },
};
const FRAMES = 90;

/** bindings/c/figure8.c's run: each effector's figure-eight about its start, every frame's
 * targets, rotations, world transforms, residuals and report, in its file layout ("PFF8"). */
function figureEight(pf, dbBytes, settings) {
  const db = pf.loadDatabase(dbBytes);
  const character = pf.characterFromBVH(readFileSync(CHARACTER, 'utf8'), { name: '005_01.bvh' });
  const solver = pf.createSolver(db, { character, method: 'apf', settings });
  const [joints, effectors, cm] = [solver.jointCount, solver.effectorCount, character.cmPerUnit];
  const up = character.upAxis === 'z' ? 2 : 1;
  const start = solver.effectorPositions();
  const rows = [];
  for (let f = 0; f < FRAMES; f++) {
    const t = 6.283185307179586 * f / FRAMES;
    const targets = Float64Array.from(start);
    for (let k = 0; k < effectors; k++) {
      targets[3 * k] += 12.0 * Math.sin(t + k) / cm;
      targets[3 * k + up] += 8.0 * Math.sin(2.0 * (t + k)) / cm;
    }
    const r = solver.step(targets);
    const report = [r.iterations, r.residualCm, r.reached ? 1 : 0, r.candidates, r.orientationErrorDeg, r.lookAtErrorDeg];
    rows.push(targets, solver.rotations(), solver.transforms('world'), solver.residuals(), Float64Array.from(report));
  }
  [solver, character, db].forEach((o) => o.free());
  return { joints, effectors, rows };
}

function pff8({ joints, effectors, rows }) {
  const header = Buffer.alloc(20);
  header.write('PFF8', 0, 'latin1');
  [1, FRAMES, joints, effectors].forEach((v, i) => header.writeUInt32LE(v, 4 + 4 * i));
  return Buffer.concat([header, ...rows.map((r) => Buffer.from(r.buffer, r.byteOffset, r.byteLength))]);
}

test('the figure-eights equal the Python Solver, bit for bit or within 1e-9 cm', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const dbs = databases();
  const out = mkdtempSync(join(tmpdir(), 'posefield-web-f8-'));
  for (const [mode, settings] of Object.entries(MODES)) {
    await t.test(mode, () => {
      const run = figureEight(pf, readFileSync(dbs[mode]), settings);
      assert.equal(run.joints, 100);
      const file = join(out, `${mode}.bin`);
      writeFileSync(file, pff8(run));
      const result = pythonSolver('replay', file, dbs[mode], CHARACTER, JSON.stringify(settings));
      t.diagnostic(`${mode}: ${JSON.stringify(result)}`);
      assert.equal(result.frames, FRAMES);
      const arrays = ['rotations', 'transforms', 'residuals', 'report'];
      if (arrays.every((name) => result[name].bit_equal)) return;
      assert.ok(result.max_position_diff_cm <= 1e-9, `joint positions differ by ${result.max_position_diff_cm} cm`);
      assert.ok(result.rotations.max_abs_diff <= 1e-9, `rotations differ by ${result.rotations.max_abs_diff}`);
      assert.ok(result.residuals.max_abs_diff <= 1e-9, `residuals differ by ${result.residuals.max_abs_diff} cm`);
    });
  }
  assert.equal(pf.liveHandles(), 0, 'every handle freed');
});
