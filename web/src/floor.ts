// The floor view: a top view of the hall to scale (metres), bodies at the shown pose,
// obstacles, bodies in contact in red, the contact point, the last safe pose as a ghost.
// Drag an obstacle to propose a move (dry run first); click one to select it. Wheel or the
// +/− buttons zoom (about the pointer), dragging the floor pans, Fit shows the whole hall.

import { byId, fill, fitCanvas } from "./dom";
import { metres } from "./format";
import type { GetSceneResponse, SceneBody } from "./gen/tasguard/v1/guard_pb";
import { bounds, contains, outline, shifted, trace, type Outline } from "./shapes";
import { emit, on, state } from "./state";

const PAD_PX = 30;
let view = { scale: 1, x0: 0, y1: 0, w: 0, h: 0 };
let hallBounds: [number, number, number, number] | null = null;
let dragHandler: (name: string, dx: number, dy: number) => void = () => {};
let drag: { name: string; from: [number, number]; moved: boolean } | null = null;
/** Zoom factor over the whole-hall view and the view's centre (m; NaN = the hall's centre). */
let zoom = { k: 1, cx: NaN, cy: NaN };
let pan: { from: [number, number]; cx: number; cy: number } | null = null;
const MAX_ZOOM = 16;
const clamp = (v: number, lo: number, hi: number) => Math.min(Math.max(v, lo), Math.max(lo, hi));

const toPx = (x: number, y: number): [number, number] => [
  PAD_PX + (x - view.x0) * view.scale,
  PAD_PX + (view.y1 - y) * view.scale,
];
const toM = (px: number, py: number): [number, number] => [
  view.x0 + (px - PAD_PX) / view.scale,
  view.y1 - (py - PAD_PX) / view.scale,
];

/** The scene shown: the contact scene of a refused move, else the selected pose's. */
export function shownScene(): GetSceneResponse | undefined {
  return state.check?.contactScene ?? state.scene;
}

function colour(b: SceneBody): [string, string] {
  if (b.inContact) return ["#ef4444", "#7f1d1d"];
  if (b.name === state.selected) return ["#fde68a", "#b45309"];
  if (b.obstacle && b.name.startsWith("wall")) return ["#6b7280", "#374151"];
  if (b.obstacle) return ["#fbbf24", "#92400e"];
  if (b.frame.startsWith("mono")) return ["#93c5fd", "#1e3a8a"];
  if (b.frame.startsWith("sample")) return ["#a5b4fc", "#312e81"];
  return ["#99f6e4", "#115e59"];
}

function sceneBounds(s: GetSceneResponse): [number, number, number, number] {
  let b: [number, number, number, number] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const body of s.bodies) {
    const o = outline(body);
    if (!o) continue;
    const [x0, y0, x1, y1] = bounds(o.o);
    b = [Math.min(b[0], x0), Math.min(b[1], y0), Math.max(b[2], x1), Math.max(b[3], y1)];
  }
  return b;
}

function drawBody(ctx: CanvasRenderingContext2D, b: SceneBody, o: Outline): void {
  const [fillC, stroke] = colour(b);
  if (b.paddingM > 0) {
    // The padded region is the outline's Minkowski sum with a disk: a round-joined stroke.
    ctx.save();
    trace(ctx, o, toPx, view.scale);
    ctx.lineJoin = "round";
    ctx.lineWidth = 2 * b.paddingM * view.scale;
    ctx.strokeStyle = b.inContact ? "rgba(239, 68, 68, 0.35)" : "rgba(100, 116, 139, 0.22)";
    ctx.stroke();
    ctx.restore();
  }
  trace(ctx, o, toPx, view.scale);
  ctx.fillStyle = fillC;
  ctx.fill();
  ctx.lineWidth = b.inContact ? 2 : 1;
  ctx.strokeStyle = stroke;
  ctx.stroke();
}

/** The part of the floor in view (m): x0, y0, x1, y1. */
function visible(): [number, number, number, number] {
  return [view.x0, view.y1 - view.h / view.scale, view.x0 + view.w / view.scale, view.y1];
}

/** Grid step (m): 1 m, or 0.1 m when a metre is wider than 250 px. Labels every 5 steps. */
const gridStep = () => (view.scale > 250 ? 0.1 : 1);
const isMajor = (v: number) => Math.abs(v / (5 * gridStep()) - Math.round(v / (5 * gridStep()))) < 1e-6;

function grid(ctx: CanvasRenderingContext2D, b: [number, number, number, number]): void {
  ctx.save();
  const st = gridStep();
  for (let x = Math.ceil(b[0] / st) * st; x <= b[2] + 1e-9; x += st) {
    const [px] = toPx(x, 0);
    ctx.strokeStyle = isMajor(x) ? "#d1d5db" : "#eef0f3";
    ctx.beginPath();
    ctx.moveTo(px, PAD_PX);
    ctx.lineTo(px, PAD_PX + view.h);
    ctx.stroke();
  }
  for (let y = Math.ceil(b[1] / st) * st; y <= b[3] + 1e-9; y += st) {
    const [, py] = toPx(0, y);
    ctx.strokeStyle = isMajor(y) ? "#d1d5db" : "#eef0f3";
    ctx.beginPath();
    ctx.moveTo(PAD_PX, py);
    ctx.lineTo(PAD_PX + view.w, py);
    ctx.stroke();
  }
  ctx.restore();
}

/** Axis labels every 5 grid steps, a scale bar and the zoom, in the margins. */
function labels(ctx: CanvasRenderingContext2D, b: [number, number, number, number]): void {
  ctx.save();
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = "#6b7280";
  ctx.textAlign = "center";
  // Labels every 5 grid steps, or every step when 5 steps are wider than 350 px.
  const major = 5 * gridStep() * view.scale > 350 ? gridStep() : 5 * gridStep();
  const text = (v: number) => `${Math.round(v * 10) / 10}`;
  for (let x = Math.ceil(b[0] / major) * major; x <= b[2] + 1e-9; x += major) {
    const [px] = toPx(x, 0);
    ctx.fillText(text(x), px, PAD_PX + view.h + 14);
  }
  ctx.textAlign = "right";
  for (let y = Math.ceil(b[1] / major) * major; y <= b[3] + 1e-9; y += major) {
    const [, py] = toPx(0, y);
    ctx.fillText(text(y), PAD_PX - 5, py + 4);
  }
  if (zoom.k > 1) ctx.fillText(`zoom ×${zoom.k.toFixed(1)} · Fit shows the hall`, PAD_PX + view.w, PAD_PX - 12);
  ctx.textAlign = "left";
  ctx.fillText("x (m)", PAD_PX + view.w - 30, PAD_PX + view.h + 26);
  ctx.fillText("y (m)", 2, PAD_PX - 12);
  // Scale bar: the longest of 0.1 / 0.2 / 0.5 / 1 / 2 / 5 m that fits in 140 px.
  const bar = [5, 2, 1, 0.5, 0.2, 0.1].find((m) => m * view.scale <= 140) ?? 0.1;
  const [sx, sy] = [PAD_PX, PAD_PX + view.h + 22];
  ctx.fillStyle = "#111827";
  ctx.fillRect(sx, sy, bar * view.scale, 3);
  ctx.fillText(bar < 1 ? `${bar * 100} cm` : `${bar} m`, sx + bar * view.scale + 4, sy + 5);
  ctx.restore();
}

export function drawFloor(): void {
  const canvas = byId<HTMLCanvasElement>("floor");
  const s = shownScene();
  const box = canvas.parentElement as HTMLElement;
  const cssW = Math.max(280, box.clientWidth);
  if (!s) {
    const ctx = fitCanvas(canvas, cssW, 200);
    ctx.fillStyle = "#6b7280";
    ctx.font = "14px system-ui, sans-serif";
    ctx.fillText("click the map or check a move to show a pose", 20, 100);
    return;
  }
  // Keep the frame of the whole hall steady while poses change.
  const b = (hallBounds = hallBounds ?? sceneBounds(s));
  layout(b, cssW);
  const ctx = fitCanvas(canvas, cssW, view.h + 2 * PAD_PX);
  ctx.clearRect(0, 0, cssW, view.h + 2 * PAD_PX);
  const [v0, v1, v2, v3] = visible();
  const vis: [number, number, number, number] = [Math.max(b[0], v0), Math.max(b[1], v1), Math.min(b[2], v2), Math.min(b[3], v3)];
  labels(ctx, vis);
  // Everything else inside the plot (zoomed in, shapes reach past its edges).
  ctx.save();
  ctx.beginPath();
  ctx.rect(PAD_PX, PAD_PX, view.w, view.h);
  ctx.clip();
  grid(ctx, vis);

  // Floor first, then the instrument from the highest-reaching parts down, so that what
  // stands on a table is on top.
  const placed = s.bodies
    .map((body) => ({ body, ...(outline(body) ?? { o: null, z: [0, 0] as [number, number] }) }))
    .filter((p) => p.o !== null) as { body: SceneBody; o: Outline; z: [number, number] }[];
  placed.sort((p, q) => Number(!p.body.obstacle) - Number(!q.body.obstacle) || p.z[1] - q.z[1]);
  for (const p of placed) {
    const pv = state.preview;
    const o = pv && pv.name === p.body.name ? shifted(p.o, pv.dx, pv.dy) : p.o;
    drawBody(ctx, p.body, o);
    if (pv && pv.name === p.body.name) {
      ctx.save();
      ctx.setLineDash([5, 4]);
      ctx.strokeStyle = "#92400e";
      trace(ctx, p.o, toPx, view.scale);
      ctx.stroke();
      ctx.restore();
    }
  }

  // Proposed obstacles (dry run of an add or replace): dashed.
  for (const b of state.proposed) {
    const o = outline(b);
    if (!o) continue;
    ctx.save();
    trace(ctx, o.o, toPx, view.scale);
    ctx.fillStyle = "rgba(251, 191, 36, 0.45)";
    ctx.fill();
    ctx.setLineDash([5, 3]);
    ctx.lineWidth = 2;
    ctx.strokeStyle = "#92400e";
    ctx.stroke();
    ctx.restore();
  }

  // Beam: monochromator → sample → analyser centres.
  const centres = ["mono.in", "sample.in", "analyser.in"]
    .map((n) => s.frames.find((f) => f.name === n)?.placement?.origin)
    .filter((o) => o !== undefined);
  ctx.save();
  ctx.strokeStyle = "rgba(17, 24, 39, 0.55)";
  ctx.setLineDash([4, 4]);
  ctx.beginPath();
  centres.forEach((o, k) => {
    const [px, py] = toPx(o.xM, o.yM);
    if (k === 0) ctx.moveTo(px, py);
    else ctx.lineTo(px, py);
  });
  ctx.stroke();
  ctx.restore();

  // Ghost: the last safe pose of a refused move.
  const ghost = state.check?.safeScene;
  if (ghost) {
    ctx.save();
    ctx.setLineDash([6, 3]);
    ctx.strokeStyle = "#15803d";
    ctx.lineWidth = 2;
    for (const body of ghost.bodies) {
      if (body.frame === "floor") continue;
      const o = outline(body);
      if (!o) continue;
      trace(ctx, o.o, toPx, view.scale);
      ctx.stroke();
    }
    ctx.restore();
  }

  // Contact points.
  for (const c of s.contacts) {
    if (!c.point) continue;
    const [px, py] = toPx(c.point.xM, c.point.yM);
    ctx.save();
    ctx.strokeStyle = "#7f1d1d";
    ctx.fillStyle = "rgba(255,255,255,0.85)";
    ctx.lineWidth = 2.5;
    ctx.beginPath();
    ctx.arc(px, py, 9, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(px - 5, py - 5);
    ctx.lineTo(px + 5, py + 5);
    ctx.moveTo(px + 5, py - 5);
    ctx.lineTo(px - 5, py + 5);
    ctx.stroke();
    ctx.restore();
  }

  // Obstacle names.
  ctx.save();
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = "#1f2937";
  ctx.textAlign = "center";
  for (const p of placed) {
    if (!p.body.obstacle || p.body.name.startsWith("wall")) continue;
    const [x0, y0, x1] = bounds(p.o);
    const [px, py] = toPx((x0 + x1) / 2, y0);
    ctx.fillText(p.body.name, px, py + 13);
  }
  ctx.restore();
  ctx.restore(); // the plot's clip
}

/** The view for the hall bounds `b` at the current zoom, the canvas `cssW` wide; the
 * canvas keeps the whole hall's height at any zoom, and the view stays inside the hall. */
function layout(b: [number, number, number, number], cssW: number): void {
  const w = cssW - 2 * PAD_PX;
  const s0 = w / (b[2] - b[0]);
  const h = s0 * (b[3] - b[1]);
  const scale = s0 * zoom.k;
  const [hw, hh] = [w / 2 / scale, h / 2 / scale];
  const cx = clamp(Number.isNaN(zoom.cx) ? (b[0] + b[2]) / 2 : zoom.cx, b[0] + hw, b[2] - hw);
  const cy = clamp(Number.isNaN(zoom.cy) ? (b[1] + b[3]) / 2 : zoom.cy, b[1] + hh, b[3] - hh);
  zoom = { k: zoom.k, cx, cy };
  view = { scale, x0: cx - hw, y1: cy + hh, w, h };
}

/** Zooms by `factor` about the canvas point (px, py) (CSS pixels), which keeps its place. */
export function zoomAt(factor: number, px: number, py: number): void {
  const [mx, my] = toM(px, py);
  const k = clamp(zoom.k * factor, 1, MAX_ZOOM);
  const scale = (view.scale * k) / zoom.k;
  const [x0, y1] = [mx - (px - PAD_PX) / scale, my + (py - PAD_PX) / scale];
  zoom = { k, cx: x0 + view.w / 2 / scale, cy: y1 - view.h / 2 / scale };
  drawFloor();
}

/** The whole hall again. */
export function zoomFit(): void {
  zoom = { k: 1, cx: NaN, cy: NaN };
  drawFloor();
}

/** Zoom factor and metres per CSS pixel (for tests). */
export function floorZoom(): { k: number; pxPerM: number } {
  return { k: zoom.k, pxPerM: view.scale };
}

function hit(px: number, py: number): SceneBody | undefined {
  const s = shownScene();
  if (!s) return undefined;
  const p = toM(px, py);
  return s.bodies.find((b) => {
    if (!b.obstacle || b.name.startsWith("wall")) return false;
    const o = outline(b);
    return o !== null && contains(o.o, p);
  });
}

function local(ev: MouseEvent): [number, number] {
  const r = byId<HTMLCanvasElement>("floor").getBoundingClientRect();
  return [ev.clientX - r.left, ev.clientY - r.top];
}

/** The CSS-pixel position of a floor point (m) on the floor canvas (for tests). */
export function floorPixel(x: number, y: number): [number, number] {
  return toPx(x, y);
}

export function onObstacleDrag(f: (name: string, dx: number, dy: number) => void): void {
  dragHandler = f;
}

export function initFloor(): void {
  const canvas = byId<HTMLCanvasElement>("floor");
  canvas.addEventListener("pointerdown", (ev) => {
    const [px, py] = local(ev);
    const b = hit(px, py);
    canvas.setPointerCapture(ev.pointerId);
    if (!b) {
      // The floor itself: pan (zoomed in).
      if (zoom.k > 1) pan = { from: [px, py], cx: zoom.cx, cy: zoom.cy };
      return;
    }
    drag = { name: b.name, from: toM(px, py), moved: false };
  });
  canvas.addEventListener("pointermove", (ev) => {
    const [px, py] = local(ev);
    if (pan) {
      zoom.cx = pan.cx - (px - pan.from[0]) / view.scale;
      zoom.cy = pan.cy + (py - pan.from[1]) / view.scale;
      drawFloor();
      return;
    }
    if (!drag) {
      const b = hit(px, py);
      canvas.style.cursor = b ? "grab" : zoom.k > 1 ? "move" : "default";
      const [x, y] = toM(px, py);
      fill(byId("floor-readout"), `x ${metres(x)}, y ${metres(y)}${b ? ` · ${b.name} (drag to move)` : ""}`);
      return;
    }
    const [x, y] = toM(px, py);
    const dx = Math.round((x - drag.from[0]) * 100) / 100;
    const dy = Math.round((y - drag.from[1]) * 100) / 100;
    drag.moved = drag.moved || Math.hypot(dx, dy) >= 0.02;
    if (drag.moved) {
      state.preview = { name: drag.name, dx, dy };
      drawFloor();
    }
  });
  canvas.addEventListener("pointerup", () => {
    pan = null;
    if (!drag) return;
    const d = drag;
    drag = null;
    if (d.moved && state.preview) {
      dragHandler(d.name, state.preview.dx, state.preview.dy);
    } else {
      state.selected = d.name;
      emit("selected");
    }
  });
  canvas.addEventListener(
    "wheel",
    (ev) => {
      // Zoomed fully out, scrolling down scrolls the page.
      if (zoom.k <= 1 && ev.deltaY > 0) return;
      ev.preventDefault();
      const [px, py] = local(ev);
      zoomAt(ev.deltaY < 0 ? 1.25 : 0.8, px, py);
    },
    { passive: false },
  );
  const mid = (): [number, number] => [PAD_PX + view.w / 2, PAD_PX + view.h / 2];
  byId("zoom-in").addEventListener("click", () => zoomAt(1.5, ...mid()));
  byId("zoom-out").addEventListener("click", () => zoomAt(1 / 1.5, ...mid()));
  byId("zoom-fit").addEventListener("click", zoomFit);
  for (const t of ["scene", "check", "selected", "obstacles"] as const) on(t, drawFloor);
  new ResizeObserver(() => drawFloor()).observe(canvas.parentElement as HTMLElement);
}
