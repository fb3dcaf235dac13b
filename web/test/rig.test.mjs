// One rig, many characters: a rig retargets a database onto a character once; every solver and
// batch made on it shares it and steps exactly as one made on the database would, and each
// setting goes to its owner (the rig's to the rig, a character's own to its solver).

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { test } from 'node:test';

import { PosefieldError } from '../src/index.js';
import { databases, load, sharedOrSkip } from './helpers.mjs';

test('solvers on one rig step as solvers on rigs of their own, bit for bit', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().three));
  const shared = { effectors: ['right_hand', 'left_hand', 'head'], full_body: true };
  const rig = pf.createRig(db, { settings: shared });
  assert.deepEqual(rig.effectorNames.length, 3);
  const onRig = [0, 1].map(() => rig.createSolver({ settings: { free_root: true } }));
  const alone = pf.createSolver(db, { settings: { ...shared, free_root: true } });
  assert.deepEqual(onRig[0].settings, alone.settings);
  assert.deepEqual(onRig[0].effectorNames, alone.effectorNames);
  rig.free(); // the solvers keep what they need
  const start = alone.effectorPositions();
  for (let f = 0; f < 30; f++) {
    const targets = start.map((v, i) => v + 5 * Math.sin(f / 6 + i));
    const a = onRig[0].step(targets);
    const b = alone.step(targets);
    assert.deepEqual(a, b, `frame ${f}`);
  }
  assert.deepEqual(onRig[0].rotations(), alone.rotations());
  assert.deepEqual(onRig[1].rotations().length, alone.rotations().length);
  [...onRig, alone, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});

test('each setting goes to its owner; a misplaced one throws, naming it', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().one));
  const throws = (fn, pattern) => assert.throws(fn, (e) => e instanceof PosefieldError
    && e.statusName === 'POSEFIELD_STATUS_INVALID_ARGUMENT' && pattern.test(e.message), String(pattern));
  throws(() => pf.createRig(db, { settings: { max_iterations: 3 } }), /setting max_iterations is each character's own/);
  const rig = pf.createRig(db);
  throws(() => rig.createSolver({ settings: { full_body: true } }), /full_body cannot change per character/);
  throws(() => rig.createBatch(2, { settings: { effectors: ['right_hand'] } }), /effectors cannot change per character/);
  const batch = rig.createBatch(2, { method: 'dls' });
  assert.equal(batch.rig, rig);
  assert.deepEqual(batch.sizes.characters, 2);
  [batch, rig, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});
