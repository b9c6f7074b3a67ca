// The floor view: a top view of the hall to scale (metres), bodies at the shown pose,
// obstacles, bodies in contact in red, the contact point, the last safe pose as a ghost.
// Drag an obstacle to propose a move (dry run first); click one to select it.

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

function grid(ctx: CanvasRenderingContext2D, b: [number, number, number, number]): void {
  ctx.save();
  for (let x = Math.ceil(b[0]); x <= b[2]; x++) {
    const [px] = toPx(x, 0);
    ctx.strokeStyle = x % 5 === 0 ? "#d1d5db" : "#eef0f3";
    ctx.beginPath();
    ctx.moveTo(px, PAD_PX);
    ctx.lineTo(px, PAD_PX + view.h);
    ctx.stroke();
  }
  for (let y = Math.ceil(b[1]); y <= b[3]; y++) {
    const [, py] = toPx(0, y);
    ctx.strokeStyle = y % 5 === 0 ? "#d1d5db" : "#eef0f3";
    ctx.beginPath();
    ctx.moveTo(PAD_PX, py);
    ctx.lineTo(PAD_PX + view.w, py);
    ctx.stroke();
  }
  ctx.restore();
}

/** Axis labels every 5 m and a 1 m scale bar, in the margins. */
function labels(ctx: CanvasRenderingContext2D, b: [number, number, number, number]): void {
  ctx.save();
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillStyle = "#6b7280";
  ctx.textAlign = "center";
  for (let x = Math.ceil(b[0] / 5) * 5; x <= b[2]; x += 5) {
    const [px] = toPx(x, 0);
    ctx.fillText(`${x}`, px, PAD_PX + view.h + 14);
  }
  ctx.textAlign = "right";
  for (let y = Math.ceil(b[1] / 5) * 5; y <= b[3]; y += 5) {
    const [, py] = toPx(0, y);
    ctx.fillText(`${y}`, PAD_PX - 5, py + 4);
  }
  ctx.textAlign = "left";
  ctx.fillText("x (m)", PAD_PX + view.w - 30, PAD_PX + view.h + 26);
  ctx.fillText("y (m)", 2, PAD_PX - 12);
  // Scale bar: 1 m.
  const [sx, sy] = [PAD_PX, PAD_PX + view.h + 22];
  ctx.fillStyle = "#111827";
  ctx.fillRect(sx, sy, view.scale, 3);
  ctx.fillText("1 m", sx + view.scale + 4, sy + 5);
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
  const w = cssW - 2 * PAD_PX;
  view = { scale: w / (b[2] - b[0]), x0: b[0], y1: b[3], w, h: (w * (b[3] - b[1])) / (b[2] - b[0]) };
  const ctx = fitCanvas(canvas, cssW, view.h + 2 * PAD_PX);
  ctx.clearRect(0, 0, cssW, view.h + 2 * PAD_PX);
  grid(ctx, b);
  labels(ctx, b);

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
    if (!b) return;
    drag = { name: b.name, from: toM(px, py), moved: false };
    canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener("pointermove", (ev) => {
    const [px, py] = local(ev);
    if (!drag) {
      const b = hit(px, py);
      canvas.style.cursor = b ? "grab" : "default";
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
  for (const t of ["scene", "check", "selected", "obstacles"] as const) on(t, drawFloor);
  new ResizeObserver(() => drawFloor()).observe(canvas.parentElement as HTMLElement);
}
