// Boots the page: the module, the database (?db=URL, default poses.pfdb beside the page), the
// character (?character=URL of a .glb or .bvh; default the database's own), the mode
// (?mode=reach|three); files dropped on the page replace them. ?xr=emulate installs an emulated
// headset (iwer; ?xr_fps=N its frame rate). window.posefieldPage is the page's face for tests
// and the console.

import { loadPosefield, PosefieldError } from '../src/index.js';

import { App } from './app.js';
import { emulate, vrSupported } from './xr.js';

const params = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);

const ui = {
  mode(mode, modes) {
    for (const b of document.querySelectorAll('[data-mode]')) {
      b.classList.toggle('on', b.dataset.mode === mode);
      b.disabled = !modes.includes(b.dataset.mode);
    }
    $('help').textContent = mode === 'reach'
      ? 'Drag the orange ball: the hand follows. Drag the background to look around.'
      : 'Drag the headset and the controllers: the whole body follows, stepping and turning.';
  },
  stats({ meanStepMs, lastStep }) {
    if (!lastStep) return;
    const us = (1000 * meanStepMs).toFixed(0);
    $('stats').textContent = `step ${us} µs · residual ${lastStep.residualCm.toFixed(3)} cm${lastStep.reached ? '' : ' (out of reach)'}`;
  },
  status(text, error = false) {
    $('status').textContent = text;
    $('status').classList.toggle('error', error);
  },
};

async function fetchBytes(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: ${response.status} ${response.statusText}`);
  return new Uint8Array(await response.arrayBuffer());
}

/** A character from a file's bytes: a GLB shows its own mesh; a BVH gets posefield's body. */
async function character(app, bytes, name) {
  const isGlb = /\.(glb|gltf)$/i.test(name) || (bytes[0] === 0x67 && bytes[1] === 0x6c && bytes[2] === 0x54 && bytes[3] === 0x46);
  const made = isGlb ? app.pf.characterFromGLB(bytes, { name }) : app.pf.characterFromBVH(new TextDecoder().decode(bytes), { name });
  try {
    await app.setCharacter(made, name, isGlb ? bytes : null);
  } catch (e) {
    made.free();
    throw e;
  }
}

/** A file the user dropped or chose: a database (.pfdb) or a character (.glb, .gltf, .bvh). */
async function open(app, file) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  if (/\.pfdb$/i.test(file.name)) {
    app.setDatabase(app.pf.loadDatabase(bytes), file.name);
    await app.setCharacter(null, `${file.name}'s own character`);
  } else {
    await character(app, bytes, file.name);
  }
  describe(app);
}

function describe(app) {
  ui.status(`${app.characterName} · ${app.db.poseCount.toLocaleString()} poses (${app.db.effectors.join(', ')}) from ${app.dbName}`);
}

function wire(app) {
  for (const b of document.querySelectorAll('[data-mode]')) b.addEventListener('click', () => guard(() => app.setMode(b.dataset.mode)));
  $('file').addEventListener('change', (e) => guard(() => open(app, e.target.files[0])));
  window.addEventListener('dragover', (e) => e.preventDefault());
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    if (e.dataTransfer.files.length) guard(() => open(app, e.dataTransfer.files[0]));
  });
  $('vr').addEventListener('click', () => guard(() => app.enterVR()));
}

async function guard(fn) {
  try {
    await fn();
  } catch (e) {
    ui.status(e instanceof PosefieldError ? `${e.statusName}: ${e.message}` : String(e.message ?? e), true);
    console.error(e);
  }
}

async function boot() {
  const emulator = params.get('xr') === 'emulate' ? await emulate(Number(params.get('xr_fps') ?? 90)) : null;
  const pf = await loadPosefield(new URL('posefield.wasm', document.baseURI));
  const app = new App(pf, $('view'), ui, { light: Boolean(emulator) });
  app.xr.emulator = emulator;
  const dbUrl = params.get('db') ?? 'poses.pfdb';
  app.setDatabase(pf.loadDatabase(await fetchBytes(dbUrl)), dbUrl.split('/').pop());
  const characterUrl = params.get('character');
  if (characterUrl) await character(app, await fetchBytes(characterUrl), characterUrl.split('/').pop());
  else await app.setCharacter(null, 'the database\'s own character');
  if (params.get('mode')) app.setMode(params.get('mode'));
  app.warmUpMs = app.warmUp();
  describe(app);
  wire(app);
  $('vr').hidden = !(await vrSupported());
  app.stage.renderer.setAnimationLoop((time, frame) => app.frame(time, frame));
  return app;
}

const ready = boot();
window.posefieldPage = { ready };
ready.then((app) => { window.posefieldPage.app = app; }, (e) => ui.status(`could not start: ${e.message ?? e}`, true));
