// A character from each kind of input the package takes: BVH text, GLB bytes (posefield's own
// writer, a skinned body) and a joint table in metres and +Y up, as three.js holds a skeleton;
// each animated by a solver on the shared database.

import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { test } from 'node:test';

import { CHARACTER, databases, load, pythonSolver, sharedOrSkip } from './helpers.mjs';

/** World positions (7 numbers a joint: the first 3) after stepping toward `offset` from the start. */
function reach(pf, db, character, offset) {
  const solver = pf.createSolver(db, { character });
  const target = solver.effectorPositions().map((v, k) => v + offset[k]);
  let report;
  for (let i = 0; i < 30; i++) report = solver.step(target);
  const transforms = solver.transforms('world');
  solver.free();
  return { report, transforms };
}

test('BVH text, GLB bytes and a joint table each give a character a solver animates', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(databases().one));
  const fromBVH = pf.characterFromBVH(readFileSync(CHARACTER, 'utf8'), { name: '005_01.bvh' });
  assert.equal(fromBVH.jointCount, 100);
  assert.equal(fromBVH.jointNames[fromBVH.roleJoint('right_hand')], 'CC_Base_R_Hand');
  assert.deepEqual([fromBVH.upAxis, fromBVH.cmPerUnit], ['y', 1]);

  const glb = join(mkdtempSync(join(tmpdir(), 'posefield-web-glb-')), 'cc.glb');
  pythonSolver('glb', CHARACTER, glb);
  const fromGLB = pf.characterFromGLB(readFileSync(glb));
  assert.deepEqual(fromGLB.jointNames, fromBVH.jointNames, 'the skin is the skeleton');
  assert.deepEqual([fromGLB.upAxis, fromGLB.cmPerUnit], ['y', 100], 'glTF is metres, +Y up');
  const viaGLB = reach(pf, db, fromGLB, [0.05, 0.08, 0.02]);
  assert.ok(viaGLB.report.reached && viaGLB.report.residualCm < 0.01, JSON.stringify(viaGLB.report));

  // The database's own character as an engine holds it: names, parents, offsets in metres.
  const own = db.character();
  const solver = pf.createSolver(db);
  const offsets = solver.translations().map((v) => v * own.cmPerUnit / 100);
  solver.free();
  const table = pf.characterFromJoints({ names: own.jointNames, parents: Array.from(own.parents), offsets });
  assert.deepEqual([table.cmPerUnit, table.upAxis, table.jointCount], [100, 'y', own.jointCount]);
  const inCm = reach(pf, db, own, [5, 8, 2]);
  const inMetres = reach(pf, db, table, [0.05, 0.08, 0.02]);
  assert.ok(inMetres.report.reached, JSON.stringify(inMetres.report));
  const largest = inCm.transforms.reduce((m, v, i) => (i % 7 < 3 ? Math.max(m, Math.abs(v - 100 * inMetres.transforms[i])) : m), 0);
  t.diagnostic(`the joint table in metres and the database's rig in cm differ by ${largest.toExponential(2)} cm at most`);
  // The field's candidate rows are single precision (where 0.01 cm allows it): a rig in metres
  // and one in cm round them differently, by about 1e-5 cm.
  assert.ok(largest < 1e-4, `${largest} cm`);
  [fromBVH, fromGLB, own, table, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});
