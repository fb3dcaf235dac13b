// The stage: renderer, camera and orbit controls, light, a floor, and the mirror a headset
// wearer sees their avatar in.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { Reflector } from 'three/addons/objects/Reflector.js';

/** `light`: a cheaper picture (a smaller mirror, XR at half resolution), for emulated headsets
 * in software-rendered browsers. */
export function makeStage(canvas, { light = false } = {}) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  renderer.xr.enabled = true;
  renderer.xr.setReferenceSpaceType('local-floor');
  if (light) renderer.xr.setFramebufferScaleFactor(0.5);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xe9edf2);
  scene.fog = new THREE.Fog(0xe9edf2, 8, 22);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.03, 60);
  camera.position.set(0.4, 1.3, 3.2);
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(0, 0.95, 0);
  controls.enableDamping = false;
  controls.update();

  scene.add(new THREE.HemisphereLight(0xffffff, 0x8c8579, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 2.2);
  sun.position.set(2, 4, 3);
  scene.add(sun);
  const floor = new THREE.Mesh(new THREE.CircleGeometry(12, 64), new THREE.MeshStandardMaterial({ color: 0xd5d9df, roughness: 0.95 }));
  floor.rotation.x = -Math.PI / 2;
  scene.add(floor);
  const grid = new THREE.GridHelper(12, 24, 0xaab2bd, 0xc3c9d1);
  grid.position.y = 0.001;
  scene.add(grid);

  const mirror = new Reflector(new THREE.PlaneGeometry(1.6, 2.1), {
    textureWidth: light ? 384 : 1024, textureHeight: light ? 504 : 1344, color: 0xc8ccd2, clipBias: 0.003,
  });
  mirror.position.set(0, 1.05, -1.4);
  mirror.visible = false;
  const frame = new THREE.Mesh(new THREE.BoxGeometry(1.7, 2.2, 0.04), new THREE.MeshStandardMaterial({ color: 0x5b4a3a }));
  frame.position.set(0, 1.05, -1.43);
  frame.visible = false;
  scene.add(mirror, frame);

  const resize = () => {
    const { clientWidth: w, clientHeight: h } = canvas.parentElement;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  window.addEventListener('resize', resize);
  resize();
  return { renderer, scene, camera, controls, mirror: { mirror, frame } };
}

/** Puts the mirror `distance` metres in front of a person at `position` looking along `forward`
 * (the floor's plane), facing them; shows or hides it. */
export function placeMirror({ mirror, frame }, position, forward, visible, distance = 1.4) {
  const ahead = new THREE.Vector3(forward.x, 0, forward.z).normalize();
  const at = new THREE.Vector3(position.x, 0, position.z).addScaledVector(ahead, distance);
  const yaw = Math.atan2(-ahead.x, -ahead.z);
  mirror.position.set(at.x, 1.05, at.z);
  mirror.rotation.set(0, yaw, 0);
  frame.position.copy(mirror.position).addScaledVector(ahead, 0.03);
  frame.rotation.copy(mirror.rotation);
  mirror.visible = frame.visible = visible;
}
