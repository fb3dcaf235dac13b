// A panic in the module is a trap (wasm32 aborts: nothing unwinds). The glue turns it into a
// PosefieldError with POSEFIELD_STATUS_PANIC and the message the panic hook kept, and refuses
// every later call. No input makes the real module panic, so this drives the glue with a stand-in
// module whose step traps as a panicking one would.

import assert from 'node:assert/strict';
import { test } from 'node:test';

import { Abi } from '../src/abi.js';
import { PosefieldError, Status } from '../src/index.js';

function standIn(message) {
  const memory = new WebAssembly.Memory({ initial: 1 });
  let next = 1024;
  const exports = {
    memory,
    posefield_wasm_init() {},
    posefield_wasm_alloc(n) { const at = next; next += Math.ceil(n / 8) * 8; return at; },
    posefield_wasm_free() {},
    posefield_wasm_panic_message(buf, len) {
      const bytes = new TextEncoder().encode(message);
      if (buf) new Uint8Array(memory.buffer).set(bytes.subarray(0, len), buf);
      return bytes.length;
    },
    posefield_states_step() { throw new WebAssembly.RuntimeError('unreachable'); },
    posefield_live_handles(out) { new DataView(memory.buffer).setUint32(out, 0, true); return 0; },
  };
  return new Abi({ exports });
}

test('a trap throws the panic\'s message as POSEFIELD_STATUS_PANIC, and every later call throws', () => {
  const abi = standIn('posefield panicked: index out of bounds (a bug: please report it)');
  assert.equal(abi.liveHandles(), 0);
  const step = { targets: [0, 0, 0], orientations: null, lookAt: null, roots: null, orientationWeight: 1, rootMode: 0 };
  assert.throws(() => abi.statesStep(16, step), (e) => e instanceof PosefieldError && e.status === Status.PANIC
    && e.message === 'posefield_states_step: posefield panicked: index out of bounds (a bug: please report it)');
  assert.throws(() => abi.liveHandles(), (e) => e.status === Status.PANIC && /index out of bounds.*load it again/.test(e.message));
});
