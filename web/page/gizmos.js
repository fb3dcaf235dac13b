// Targets a person drags: a ball for the hand; a headset and two controllers for the three-point
// body. A drag moves a gizmo in the plane through it that faces the camera.

import * as THREE from 'three';

function ball(color) {
  const group = new THREE.Group();
  group.add(new THREE.Mesh(new THREE.SphereGeometry(0.03, 24, 16), new THREE.MeshStandardMaterial({ color, emissive: color, emissiveIntensity: 0.35 })));
  const ring = new THREE.Mesh(new THREE.TorusGeometry(0.05, 0.004, 8, 40), new THREE.MeshBasicMaterial({ color }));
  group.add(ring);
  return group;
}

function headset() {
  const group = new THREE.Group();
  const shell = new THREE.Mesh(new THREE.BoxGeometry(0.19, 0.1, 0.1), new THREE.MeshStandardMaterial({ color: 0xeeeeee, roughness: 0.4 }));
  // As a WebXR viewer: it looks along -z.
  const visor = new THREE.Mesh(new THREE.BoxGeometry(0.17, 0.07, 0.01), new THREE.MeshStandardMaterial({ color: 0x1d2430, roughness: 0.2 }));
  visor.position.z = -0.051;
  const strap = new THREE.Mesh(new THREE.TorusGeometry(0.1, 0.008, 6, 32), new THREE.MeshStandardMaterial({ color: 0x333333 }));
  strap.rotation.x = Math.PI / 2;
  strap.position.z = 0.05;
  group.add(shell, visor, strap);
  return group;
}

function controller(color) {
  const group = new THREE.Group();
  const grip = new THREE.Mesh(new THREE.CapsuleGeometry(0.018, 0.07, 4, 12), new THREE.MeshStandardMaterial({ color: 0x2b2f36, roughness: 0.5 }));
  // As a WebXR grip: -z along the controller, the wrist behind it (+z).
  grip.rotation.x = Math.PI / 2;
  const ring = new THREE.Mesh(new THREE.TorusGeometry(0.04, 0.007, 8, 32), new THREE.MeshStandardMaterial({ color, emissive: color, emissiveIntensity: 0.3 }));
  ring.position.set(0, 0.02, -0.05);
  group.add(grip, ring);
  return group;
}

const MAKERS = { hand: () => ball(0xff8a2a), head: headset, right: () => controller(0xff8a2a), left: () => controller(0x4fb0ff) };

export class Gizmos {
  constructor(scene, camera, canvas, controls) {
    this.scene = scene;
    this.camera = camera;
    this.canvas = canvas;
    this.controls = controls;
    this.items = new Map();
    this.raycaster = new THREE.Raycaster();
    this.plane = new THREE.Plane();
    this.offset = new THREE.Vector3();
    this.dragging = null;
    this.onDrag = () => {};
    canvas.addEventListener('pointerdown', (e) => this.down(e));
    canvas.addEventListener('pointermove', (e) => this.move(e));
    canvas.addEventListener('pointerup', (e) => this.up(e));
  }

  /** Shows the gizmos named (from 'hand', 'head', 'right', 'left'), hiding the others. */
  show(names) {
    for (const name of Object.keys(MAKERS)) {
      if (!this.items.has(name)) {
        const object = MAKERS[name]();
        object.name = `gizmo-${name}`;
        this.scene.add(object);
        this.items.set(name, object);
      }
      this.items.get(name).visible = names.includes(name);
    }
  }

  get(name) { return this.items.get(name); }

  pointer(e) {
    const rect = this.canvas.getBoundingClientRect();
    return new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
  }

  down(e) {
    this.raycaster.setFromCamera(this.pointer(e), this.camera);
    const visible = [...this.items.values()].filter((o) => o.visible);
    const hit = this.raycaster.intersectObjects(visible, true)[0];
    if (!hit) return;
    let object = hit.object;
    while (!visible.includes(object)) object = object.parent;
    this.dragging = object;
    this.plane.setFromNormalAndCoplanarPoint(this.camera.getWorldDirection(new THREE.Vector3()).negate(), object.position);
    this.offset.copy(object.position).sub(this.raycaster.ray.intersectPlane(this.plane, new THREE.Vector3()) ?? object.position);
    this.controls.enabled = false;
    this.canvas.setPointerCapture(e.pointerId);
    e.preventDefault();
  }

  move(e) {
    if (!this.dragging) return;
    this.raycaster.setFromCamera(this.pointer(e), this.camera);
    const at = this.raycaster.ray.intersectPlane(this.plane, new THREE.Vector3());
    if (!at) return;
    this.dragging.position.copy(at.add(this.offset));
    this.onDrag(this.dragging);
  }

  up(e) {
    if (!this.dragging) return;
    this.dragging = null;
    this.controls.enabled = true;
    this.canvas.releasePointerCapture(e.pointerId);
  }
}
