// Every kind of bad input throws a PosefieldError with the ABI's status and message, and leaves
// what it was given as it was: database bytes truncated or with a byte flipped, NaN, wrong
// lengths, a GLB without a skin, wrong types, use after free().

import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { test } from 'node:test';

import { PosefieldError, Status } from '../src/index.js';
import { REPO, databases, load, sharedOrSkip } from './helpers.mjs';

const TINY_DB = join(REPO, 'tests', 'data', 'arm_yup_cm_format3.pfdb');
const BAD = join(REPO, 'tests', 'bad_inputs');

/** Asserts `fn` throws a PosefieldError of `status` whose message says `says`. */
function throws(fn, status, says) {
  assert.throws(fn, (e) => {
    assert.ok(e instanceof PosefieldError, `${e} is not a PosefieldError`);
    assert.equal(e.statusName, status, e.message);
    assert.equal(e.status, Status[status.replace('POSEFIELD_STATUS_', '')]);
    assert.ok(e.message.includes(says), `'${e.message}' does not say '${says}'`);
    return true;
  });
}

/** A GLB of a JSON document alone (no BIN chunk). */
function glb(document) {
  let json = Buffer.from(JSON.stringify(document));
  json = Buffer.concat([json, Buffer.alloc(-json.length % 4 & 3, ' ')]);
  const header = Buffer.alloc(20);
  header.write('glTF', 0, 'latin1');
  header.writeUInt32LE(2, 4);
  header.writeUInt32LE(20 + json.length, 8);
  header.writeUInt32LE(json.length, 12);
  header.write('JSON', 16, 'latin1');
  return new Uint8Array(Buffer.concat([header, json]));
}

test('truncated, flipped and foreign database bytes throw, saying why', async () => {
  const pf = await load();
  throws(() => pf.loadDatabase(readFileSync(join(BAD, 'truncated.pfdb'))), 'POSEFIELD_STATUS_DATABASE', 'the database bytes');
  throws(() => pf.loadDatabase(readFileSync(join(BAD, 'flipped_byte.pfdb'))), 'POSEFIELD_STATUS_DATABASE', 'checksum');
  throws(() => pf.loadDatabase(readFileSync(join(BAD, 'newer_version.pfdb'))), 'POSEFIELD_STATUS_DATABASE', 'newer');
  throws(() => pf.loadDatabase(new Uint8Array(0)), 'POSEFIELD_STATUS_DATABASE', 'the database bytes');
  throws(() => pf.loadDatabase('poses.pfdb'), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'Uint8Array');
  assert.equal(pf.liveHandles(), 0);
});

test('the shared database truncated or with a byte flipped throws', async (t) => {
  if (!sharedOrSkip(t)) return;
  const pf = await load();
  const bytes = readFileSync(databases().one);
  pf.loadDatabase(bytes).free();
  throws(() => pf.loadDatabase(bytes.subarray(0, bytes.length >> 1)), 'POSEFIELD_STATUS_DATABASE', 'the database bytes');
  const flipped = Uint8Array.from(bytes);
  flipped[flipped.length - 1000] ^= 0x10;
  throws(() => pf.loadDatabase(flipped), 'POSEFIELD_STATUS_DATABASE', 'checksum');
});

test('bad characters throw: BVH text cut short, a GLB without a skin, a truncated GLB, a bad joint table', async () => {
  const pf = await load();
  throws(() => pf.characterFromBVH('HIERARCHY\nROOT Hips\n{', { name: 'cut.bvh' }), 'POSEFIELD_STATUS_BVH', 'cut.bvh');
  const skinless = glb({ asset: { version: '2.0' }, nodes: [{ name: 'box' }], scenes: [{ nodes: [0] }] });
  throws(() => pf.characterFromGLB(skinless, { name: 'box.glb' }), 'POSEFIELD_STATUS_GLTF', 'no skin');
  throws(() => pf.characterFromGLB(readFileSync(join(BAD, 'truncated.glb'))), 'POSEFIELD_STATUS_GLTF', 'character.glb');
  throws(() => pf.characterFromBVH(42), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'string');
  const table = { names: ['Hips', 'Spine'], parents: [-1, 0], offsets: [0, 1, 0] };
  throws(() => pf.characterFromJoints(table), 'POSEFIELD_STATUS_WRONG_LENGTH', 'offsets');
  throws(() => pf.characterFromJoints({ ...table, parents: [-1] }), 'POSEFIELD_STATUS_WRONG_LENGTH', 'parents');
  throws(() => pf.characterFromJoints({ ...table, offsets: [0, 1, 0, 0, NaN, 0] }), 'POSEFIELD_STATUS_RIG', 'non-finite offset');
  throws(() => pf.characterFromJoints({ ...table, offsets: [0, 1, 0, 0, 1, 0] }), 'POSEFIELD_STATUS_RIG', 'no spine');
  assert.equal(pf.liveHandles(), 0);
});

test('NaN, wrong lengths, unknown names and settings throw and change nothing', async () => {
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(TINY_DB));
  throws(() => pf.createSolver(db, { method: 'magic' }), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'magic');
  throws(() => pf.createSolver(db, { settings: { max_iteratons: 3 } }), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'max_iteratons');
  throws(() => pf.createSolver(db, { settings: { effectors: ['left_foot'] } }), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'left_foot');
  const solver = pf.createSolver(db);
  const before = solver.rotations();
  const target = solver.effectorPositions();
  throws(() => solver.step([NaN, 0, 0]), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'finite');
  throws(() => solver.step([0, 0]), 'POSEFIELD_STATUS_WRONG_LENGTH', '3 (x, y, z for each of 1 effector(s) of 1 character(s))');
  throws(() => solver.step(target, { orientations: [0, 0, 1] }), 'POSEFIELD_STATUS_WRONG_LENGTH', 'orientations');
  throws(() => solver.step(target, { lookAt: [1, 2] }), 'POSEFIELD_STATUS_WRONG_LENGTH', 'look_at');
  throws(() => solver.step(target, { root: [0, 0, 0] }), 'POSEFIELD_STATUS_WRONG_LENGTH', 'root');
  throws(() => solver.step(target, { root: [0, 0, 0, 0, 0, 0, Infinity] }), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'finite');
  throws(() => solver.step(target, { rootMode: 'floating' }), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'floating');
  throws(() => solver.step('here'), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'targets');
  throws(() => solver.step(null), 'POSEFIELD_STATUS_NULL_POINTER', 'targets');
  throws(() => solver.transforms('screen'), 'POSEFIELD_STATUS_INVALID_ARGUMENT', 'screen');
  throws(() => solver.rotations(new Float64Array(2)), 'POSEFIELD_STATUS_WRONG_LENGTH', 'a Float64Array of 2, a Float64Array of');
  assert.deepEqual(solver.rotations(), before, 'a failed step moved nothing');
  assert.ok(solver.step(target).residualCm < 0.5);
  [solver, db].forEach((o) => o.free());
  assert.equal(pf.liveHandles(), 0);
});

test('use after free() throws the ABI\'s INVALID_HANDLE; free() twice does nothing', async () => {
  const pf = await load();
  const db = pf.loadDatabase(readFileSync(TINY_DB));
  const character = db.character();
  const solver = pf.createSolver(db, { character });
  const target = solver.effectorPositions();
  solver.free();
  solver.free();
  throws(() => solver.step(target), 'POSEFIELD_STATUS_INVALID_HANDLE', 'states is not a live PosefieldStates: freed already');
  throws(() => solver.rotations(), 'POSEFIELD_STATUS_INVALID_HANDLE', 'freed already');
  character.free();
  throws(() => character.jointCount, 'POSEFIELD_STATUS_INVALID_HANDLE', 'character is not a live PosefieldCharacter');
  throws(() => pf.createSolver(db, { character }), 'POSEFIELD_STATUS_INVALID_HANDLE', 'freed already');
  throws(() => pf.createSolver(character), 'POSEFIELD_STATUS_INVALID_HANDLE', 'expected a database');
  db.free();
  throws(() => db.poseCount, 'POSEFIELD_STATUS_INVALID_HANDLE', 'db is not a live PosefieldDatabase');
  throws(() => pf.createSolver(db), 'POSEFIELD_STATUS_INVALID_HANDLE', 'freed already');
  assert.equal(pf.liveHandles(), 0);
});
