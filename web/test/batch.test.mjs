// A batch in the module steps its characters one after another on the calling thread (there are
// no threads), each exactly as a lone solver would: the same bits.

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { test } from 'node:test';

import { databases, load, sharedOrSkip } from './helpers.mjs';

test('a batch of 3 steps each character as a lone solver does, bit for bit', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().one));
  const batch = pf.createBatch(db, 3);
  assert.deepEqual(batch.sizes, { characters: 3, joints: 22, effectors: 1 });
  const lone = [0, 1, 2].map(() => pf.createSolver(db));
  const start = lone[0].effectorPositions();
  for (let f = 0; f < 40; f++) {
    const targets = new Float64Array(9);
    for (let c = 0; c < 3; c++) {
      targets.set([start[0] + 10 * Math.sin(f / 7 + c), start[1] + 6 * Math.cos(f / 5 + c), start[2] + 3 * c], 3 * c);
      lone[c].step(targets.subarray(3 * c, 3 * c + 3));
    }
    batch.step(targets);
  }
  const together = batch.rotations();
  const apart = lone.map((s) => Array.from(s.rotations())).flat();
  assert.deepEqual(Array.from(together), apart);
  assert.equal(batch.reports().length, 3);
  batch.setSettings(1, { max_iterations: 3 });
  assert.throws(() => batch.setSettings(1, { full_body: true }), /full_body/);
  assert.throws(() => batch.setSettings(1.5, {}), /whole number/);
  assert.throws(() => pf.createBatch(db, 3.5), /count must be a whole number/);
  assert.throws(() => pf.createBatch(db, 0), /1 to 1000000 characters, 0 asked for/);
  [...lone, batch, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});
