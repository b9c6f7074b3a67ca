// The 3-D view (three.js, a bundle of its own, loaded on demand): the same world-space
// shapes as the floor view, turnable with the mouse (drag to turn, wheel to zoom, right
// drag to pan), z up. Bodies in contact red, the contact point marked, the last safe pose
// as a green wireframe, walls translucent so that the instrument stays visible.

import {
  AmbientLight,
  BoxGeometry,
  BufferGeometry,
  CapsuleGeometry,
  CylinderGeometry,
  DirectionalLight,
  EdgesGeometry,
  GridHelper,
  Group,
  LineBasicMaterial,
  LineSegments,
  Mesh,
  MeshLambertMaterial,
  PerspectiveCamera,
  Quaternion,
  Scene,
  SphereGeometry,
  Vector3,
  WebGLRenderer,
} from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import type { GetSceneResponse, SceneBody } from "./gen/tasguard/v1/guard_pb";

interface View {
  el: HTMLElement;
  renderer: WebGLRenderer;
  camera: PerspectiveCamera;
  controls: OrbitControls;
  scene: Scene;
  content: Group;
}

let view: View | null = null;

function webglAvailable(): boolean {
  const c = document.createElement("canvas");
  return !!(c.getContext("webgl2") ?? c.getContext("webgl"));
}

function colour(b: SceneBody): [number, number] {
  if (b.inContact) return [0xef4444, 1];
  if (b.obstacle && b.name.startsWith("wall")) return [0x9ca3af, 0.25];
  if (b.obstacle) return [0xf59e0b, 0.95];
  if (b.frame.startsWith("mono")) return [0x60a5fa, 1];
  if (b.frame.startsWith("sample")) return [0x818cf8, 1];
  return [0x2dd4bf, 1];
}

/** A mesh geometry placed in the world for a scene body. */
function geometry(b: SceneBody): { g: BufferGeometry; pos: Vector3; q: Quaternion } | null {
  const s = b.shape;
  const z = new Vector3(0, 0, 1);
  switch (s.case) {
    case "box": {
      const { center: c, size: d } = s.value;
      if (!c || !d) return null;
      const q = new Quaternion().setFromAxisAngle(z, (s.value.yawDeg * Math.PI) / 180);
      return { g: new BoxGeometry(d.xM, d.yM, d.zM), pos: new Vector3(c.xM, c.yM, c.zM), q };
    }
    case "cylinder": {
      const p = s.value.base;
      if (!p) return null;
      const q = new Quaternion().setFromUnitVectors(new Vector3(0, 1, 0), z);
      return { g: new CylinderGeometry(s.value.radiusM, s.value.radiusM, s.value.heightM, 32), pos: new Vector3(p.xM, p.yM, p.zM + s.value.heightM / 2), q };
    }
    case "sphere": {
      const c = s.value.center;
      if (!c) return null;
      return { g: new SphereGeometry(s.value.radiusM, 24, 16), pos: new Vector3(c.xM, c.yM, c.zM), q: new Quaternion() };
    }
    case "capsule": {
      const { a, b: e } = s.value;
      if (!a || !e) return null;
      const va = new Vector3(a.xM, a.yM, a.zM);
      const vb = new Vector3(e.xM, e.yM, e.zM);
      const dir = vb.clone().sub(va);
      const len = dir.length();
      const q = len > 0 ? new Quaternion().setFromUnitVectors(new Vector3(0, 1, 0), dir.normalize()) : new Quaternion();
      return { g: new CapsuleGeometry(s.value.radiusM, len, 8, 16), pos: va.add(vb).multiplyScalar(0.5), q };
    }
    default:
      return null;
  }
}

function build(el: HTMLElement): View {
  const renderer = new WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xf8fafc);
  el.replaceChildren(renderer.domElement);
  const camera = new PerspectiveCamera(45, 1, 0.1, 200);
  camera.up.set(0, 0, 1);
  const scene = new Scene();
  scene.add(new AmbientLight(0xffffff, 1.6));
  const sun = new DirectionalLight(0xffffff, 2.2);
  sun.position.set(-6, -10, 14);
  scene.add(sun);
  const grid = new GridHelper(40, 40, 0xcbd5e1, 0xe2e8f0);
  grid.rotation.x = Math.PI / 2;
  scene.add(grid);
  const content = new Group();
  scene.add(content);
  const controls = new OrbitControls(camera, renderer.domElement);
  const v: View = { el, renderer, camera, controls, scene, content };
  controls.addEventListener("change", () => render(v));
  new ResizeObserver(() => resize(v)).observe(el);
  return v;
}

function resize(v: View): void {
  const w = Math.max(200, v.el.clientWidth);
  const hgt = Math.round(w * 0.75);
  v.renderer.setSize(w, hgt);
  v.camera.aspect = w / hgt;
  v.camera.updateProjectionMatrix();
  render(v);
}

function render(v: View): void {
  v.renderer.render(v.scene, v.camera);
}

function clear(g: Group): void {
  for (const o of g.children.slice()) {
    g.remove(o);
    if (o instanceof Mesh || o instanceof LineSegments) {
      o.geometry.dispose();
      (o.material as { dispose(): void }).dispose();
    }
  }
}

/** Shows a scene (and, for a refused move, the last safe pose as a green wireframe). */
export function show(el: HTMLElement, s: GetSceneResponse, ghost?: GetSceneResponse): void {
  if (!webglAvailable()) {
    el.replaceChildren(Object.assign(document.createElement("p"), { className: "muted", textContent: "The 3-D view needs WebGL, which this browser does not offer. The floor view shows the same bodies." }));
    return;
  }
  const first = view === null || view.el !== el;
  if (first) view = build(el);
  const v = view as View;
  clear(v.content);
  for (const b of s.bodies) {
    const geo = geometry(b);
    if (!geo) continue;
    const [c, opacity] = colour(b);
    const mesh = new Mesh(geo.g, new MeshLambertMaterial({ color: c, transparent: opacity < 1, opacity }));
    mesh.position.copy(geo.pos);
    mesh.quaternion.copy(geo.q);
    v.content.add(mesh);
    const edges = new LineSegments(new EdgesGeometry(geo.g, 30), new LineBasicMaterial({ color: b.inContact ? 0x7f1d1d : 0x334155, transparent: true, opacity: 0.5 }));
    edges.position.copy(geo.pos);
    edges.quaternion.copy(geo.q);
    v.content.add(edges);
  }
  for (const b of ghost?.bodies ?? []) {
    if (b.frame === "floor") continue;
    const geo = geometry(b);
    if (!geo) continue;
    const wire = new LineSegments(new EdgesGeometry(geo.g, 30), new LineBasicMaterial({ color: 0x15803d }));
    wire.position.copy(geo.pos);
    wire.quaternion.copy(geo.q);
    v.content.add(wire);
  }
  for (const c of s.contacts) {
    if (!c.point) continue;
    const dot = new Mesh(new SphereGeometry(0.12, 16, 12), new MeshLambertMaterial({ color: 0x7f1d1d }));
    dot.position.set(c.point.xM, c.point.yM, c.point.zM);
    v.content.add(dot);
  }
  if (first) {
    const o = s.frames.find((f) => f.name === "sample.in")?.placement?.origin;
    const t = new Vector3(o?.xM ?? 0, o?.yM ?? 0, 0.5);
    v.controls.target.copy(t);
    v.camera.position.copy(t.clone().add(new Vector3(-7, -11, 9)));
    v.controls.update();
    resize(v);
  }
  render(v);
}
