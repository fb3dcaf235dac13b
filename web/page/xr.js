// WebXR (immersive-vr): the headset's and the controllers' poses become the three-point body's
// targets, each frame, in the page's world (the 'local-floor' reference space). With ?xr=emulate
// an emulated headset and controllers (npm's iwer) stand in for real ones.

import * as THREE from 'three';

/** The head joint from the eyes, in the headset's axes (x right, y up, -z where it looks): below
 * them and behind. */
export const HEAD_FROM_VIEWER = new THREE.Vector3(0, -0.08, 0.09);
/** The wrist (posefield's hand joint) from a controller's grip, in the grip's axes: behind the
 * palm. */
export const WRIST_FROM_GRIP = new THREE.Vector3(0, 0, 0.06);

/** Where a device at (`position`, `quaternion`) puts its joint: the pose plus `offset` in its axes. */
export function jointOf(position, quaternion, offset) {
  return offset.clone().applyQuaternion(quaternion).add(position);
}

function poseOf(xrPose) {
  if (!xrPose) return null;
  const { position: p, orientation: q } = xrPose.transform;
  return { position: new THREE.Vector3(p.x, p.y, p.z), quaternion: new THREE.Quaternion(q.x, q.y, q.z, q.w) };
}

/** The headset's and controllers' poses of an XR frame, and the targets they make:
 * { head, right, left, lookAt } (world points; a missing controller: null). */
export function trackers(frame, space, session) {
  const viewer = poseOf(frame.getViewerPose(space));
  if (!viewer) return null;
  const out = { head: jointOf(viewer.position, viewer.quaternion, HEAD_FROM_VIEWER), right: null, left: null, viewer };
  out.lookAt = new THREE.Vector3(0, 0, -1).applyQuaternion(viewer.quaternion).add(viewer.position);
  for (const source of session.inputSources) {
    if (!source.gripSpace || !(source.handedness === 'right' || source.handedness === 'left')) continue;
    const grip = poseOf(frame.getPose(source.gripSpace, space));
    if (grip) out[source.handedness] = jointOf(grip.position, grip.quaternion, WRIST_FROM_GRIP);
  }
  return out;
}

export async function vrSupported() {
  try {
    return Boolean(navigator.xr && (await navigator.xr.isSessionSupported('immersive-vr')));
  } catch {
    return false;
  }
}

/** Starts an immersive-vr session on `renderer`; `onEnd` when it ends. */
export async function enterVR(renderer, onEnd) {
  const session = await navigator.xr.requestSession('immersive-vr', { optionalFeatures: ['local-floor'] });
  session.addEventListener('end', onEnd);
  await renderer.xr.setSession(session);
  return session;
}

/** An emulated headset and controllers (iwer: a Meta Quest 3, at `frameRate` frames a second),
 * installed over the browser's WebXR, and how to put each device where its joint (head or
 * wrist) is to be. */
export async function emulate(frameRate = 90) {
  const { XRDevice, metaQuest3 } = await import('iwer');
  const config = { ...metaQuest3, internalNominalFrameRate: frameRate, supportedFrameRates: [frameRate] };
  const device = new XRDevice(config, { stereoEnabled: true });
  device.installRuntime({ forceInstall: true });
  device.position.set(0, 1.6, 0);
  return {
    device,
    /** Puts `kind` ('head', 'right', 'left') so that its joint is at `joint` (world, a
     * THREE.Vector3) with the device turned by `quaternion`. */
    place(kind, joint, quaternion) {
      const q = quaternion ?? new THREE.Quaternion();
      if (kind === 'head') {
        const p = joint.clone().sub(HEAD_FROM_VIEWER.clone().applyQuaternion(q));
        device.position.set(p.x, p.y, p.z);
        device.quaternion.set(q.x, q.y, q.z, q.w);
        return;
      }
      const controller = device.controllers[kind];
      const offset = metaQuest3.controllerConfig.layout[kind].gripOffsetMatrix;
      // target ray · grip offset · wrist = joint: the target ray's pose from the joint's.
      const gp = new THREE.Vector3(), gq = new THREE.Quaternion(), gs = new THREE.Vector3();
      new THREE.Matrix4().fromArray(offset ?? new THREE.Matrix4().elements).decompose(gp, gq, gs);
      const rayQ = q.clone().multiply(gq.clone().invert());
      const p = joint.clone().sub(jointOf(gp, gq, WRIST_FROM_GRIP).applyQuaternion(rayQ));
      controller.position.set(p.x, p.y, p.z);
      controller.quaternion.set(rayQ.x, rayQ.y, rayQ.z, rayQ.w);
    },
  };
}
