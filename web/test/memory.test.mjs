// Nothing leaks: 100,000 steps leave the module's memory where it was after the first 1,000;
// objects made and freed (or dropped and garbage-collected: the FinalizationRegistry) leave no
// live handle and no growth.

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { test } from 'node:test';
import { setFlagsFromString } from 'node:v8';
import { runInNewContext } from 'node:vm';

import { databases, load, sharedOrSkip } from './helpers.mjs';

setFlagsFromString('--expose-gc');
const gc = runInNewContext('gc');

/** Step `n` times along a figure-eight about `start`, from step `from`. */
function walk(solver, start, from, n) {
  const targets = new Float64Array(start.length);
  const out = new Float64Array(7 * solver.jointCount);
  for (let i = from; i < from + n; i++) {
    const t = 2 * Math.PI * (i % 120) / 120;
    for (let k = 0; k < start.length; k += 3) {
      targets[k] = start[k] + 12 * Math.sin(t + k);
      targets[k + 1] = start[k + 1] + 8 * Math.sin(2 * (t + k));
      targets[k + 2] = start[k + 2];
    }
    solver.step(targets);
    solver.transforms('world', out);
  }
}

test('100,000 steps leave the module\'s memory where it was after the first 1,000', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().three));
  const settings = { effectors: ['right_hand', 'left_hand', 'head'], full_body: true, free_root: true };
  const solver = pf.createSolver(db, { settings });
  const start = solver.effectorPositions();
  walk(solver, start, 0, 1000);
  const after1000 = pf.memoryBytes();
  walk(solver, start, 1000, 99_000);
  const after100000 = pf.memoryBytes();
  t.diagnostic(`module memory: ${after1000} bytes after 1,000 steps, ${after100000} after 100,000`);
  assert.equal(after100000, after1000);
  [solver, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});

test('solvers made and freed, or dropped and collected, leave nothing behind', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().one));
  const character = db.character();
  const cycle = () => {
    const solver = pf.createSolver(db, { character });
    walk(solver, solver.effectorPositions(), 0, 10);
    return solver;
  };
  cycle().free();
  const baseline = pf.memoryBytes();
  for (let i = 0; i < 50; i++) cycle().free();
  assert.equal(pf.liveHandles(), 2, 'the database and the character');
  assert.equal(pf.memoryBytes(), baseline, 'made and freed 50 times: no growth');
  for (let i = 0; i < 20; i++) cycle();
  assert.equal(pf.liveHandles(), 42, 'dropped, not yet collected: each its states and the rig of its own');
  for (let i = 0; i < 20 && pf.liveHandles() > 2; i++) {
    gc();
    await new Promise((resolve) => setTimeout(resolve, 10));
  }
  assert.equal(pf.liveHandles(), 2, 'the FinalizationRegistry freed the solvers dropped');
  const collected = pf.memoryBytes();
  for (let i = 0; i < 50; i++) cycle().free();
  assert.equal(pf.memoryBytes(), collected, 'what the collected solvers held is used again');
  [character, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
  t.diagnostic(`module memory: ${baseline} bytes with one solver, ${collected} after 20 dropped and collected`);
});
