// A step's aims and root as typed arrays: an orientation goal for the hand, a look-at point for
// the head, the root given (where it then stands) or its ground (full body); met as the report
// says, and the same numbers (within 1e-9) the Python Solver gives for the same steps.

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { test } from 'node:test';

import { databases, load, pythonSolver, sharedOrSkip } from './helpers.mjs';

test('orientations, a look-at point and a given root are met, as the Python Solver meets them', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().one));
  const own = db.character();
  const [hand, head] = [own.roleJoint('right_hand'), own.roleJoint('head')];
  const solver = pf.createSolver(db);
  const bones = solver.transforms('world');
  const orientation = Array.from(bones.subarray(7 * hand + 3, 7 * hand + 7));
  const target = Array.from(solver.effectorPositions().map((v, k) => v + [-6, 8, 10][k]));
  const lookAt = [bones[7 * head] + 60, bones[7 * head + 1] - 20, bones[7 * head + 2] + 200];
  const root = [40, 95, -20, 0, Math.sin(0.3), 0, Math.cos(0.3)];
  const steps = [
    ...Array.from({ length: 15 }, () => ({ target, orientation, look_at: lookAt })),
    { target: target.map((v, k) => v + [40, 0, -20][k]), root },
  ];
  const reports = steps.map((s) => solver.step(s.target, { orientations: s.orientation, lookAt: s.look_at, root: s.root }));
  const aimed = reports[14];
  assert.ok(aimed.reached && aimed.orientationErrorDeg < 0.01 && aimed.lookAtErrorDeg < 0.01, JSON.stringify(aimed));
  const placed = solver.root();
  assert.ok(placed.every((v, k) => Math.abs(v - root[k]) < 1e-9), `${placed} is not ${root}`);
  const python = pythonSolver('aims', databases().one, JSON.stringify(steps));
  const largest = solver.rotations().reduce((m, v, i) => Math.max(m, Math.abs(v - python.rotations[i])), 0);
  t.diagnostic(`aimed: ${JSON.stringify(aimed)}; rotations differ from Python's by ${largest.toExponential(2)} at most`);
  assert.ok(largest <= 1e-9, `${largest}`);
  assert.ok(Math.abs(reports[15].residualCm - python.report[0]) <= 1e-9);
  solver.free();

  const full = pf.createSolver(db, { settings: { full_body: true } });
  full.step(full.effectorPositions(), { root: [10, 0, 5, 0, 0, 0, 1], rootMode: 'ground' });
  const [x, y, z] = full.root();
  assert.ok(Math.hypot(x - 10, z - 5) < 20 && y > 50, `${[x, y, z]}: the root stands over its ground`);
  [full, own, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});
