// The README's use of the package, type-checked (web/test/types.test.mjs runs tsc --strict on it):
// the declarations in src/index.d.ts say what src/index.js does.
import { loadPosefield, PosefieldError, type StepReport } from '../src/index.js';

export async function reachOnce(dbBytes: Uint8Array, glb: ArrayBuffer): Promise<StepReport> {
  const pf = await loadPosefield(new URL('../dist/posefield.wasm', import.meta.url));
  const db = pf.loadDatabase(dbBytes);
  const character = pf.characterFromGLB(glb);
  const solver = pf.createSolver(db, { character, settings: { effectors: ['right_hand', 'left_hand', 'head'], full_body: true, free_root: true } });
  const targets = new Float64Array(9);
  solver.effectorPositions().forEach((v, i) => { targets[i] = v + 0.02; });
  const bones: Float64Array = new Float64Array(7 * solver.jointCount);
  try {
    const report = solver.step(targets, { lookAt: [0, 1.6, 1] });
    solver.transforms('world', bones);
    return report;
  } catch (e) {
    if (e instanceof PosefieldError) console.error(e.statusName, e.message);
    throw e;
  } finally {
    [solver, character, db].forEach((o) => o.free());
  }
}
