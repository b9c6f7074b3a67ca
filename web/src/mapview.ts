// The configuration-space view: cells, road map, planned path, checked move, dry-run
// probes, and the pose shown in the floor view. Click: first the start, then the goal.

import { byId, fill, fitCanvas, h } from "./dom";
import { deg, poseOf, type Pose } from "./format";
import { cellAt, COLLISION, extent, LIMITS, planeOf, poseAt, type MapModel } from "./mapmodel";
import { on, state } from "./state";

const M = { left: 46, right: 10, top: 10, bottom: 34 };
const COLOURS: Record<number, [number, number, number]> = {
  0: [251, 251, 251],
  [COLLISION]: [192, 57, 43],
  [LIMITS]: [160, 166, 176],
};

let image: HTMLCanvasElement | null = null;
let imageOf: MapModel | null = null;
let clickHandler: (q: Pose, x: number, y: number) => void = () => {};

/** Geometry of the last drawing (CSS pixels). */
let geom = { w: 0, h: 0, xmin: 0, xmax: 1, ymin: 0, ymax: 1 };

function cellsImage(m: MapModel): HTMLCanvasElement {
  if (image && imageOf === m) return image;
  const c = document.createElement("canvas");
  c.width = m.nx;
  c.height = m.ny;
  const ctx = c.getContext("2d");
  if (!ctx) throw new Error("no 2-D canvas");
  const img = ctx.createImageData(m.nx, m.ny);
  for (let j = 0; j < m.ny; j++) {
    const row = m.ny - 1 - j; // y grows upwards
    for (let i = 0; i < m.nx; i++) {
      const [r, g, b] = COLOURS[m.cells[j * m.nx + i]] ?? [0, 0, 0];
      const k = 4 * (row * m.nx + i);
      img.data[k] = r;
      img.data[k + 1] = g;
      img.data[k + 2] = b;
      img.data[k + 3] = 255;
    }
  }
  ctx.putImageData(img, 0, 0);
  image = c;
  imageOf = m;
  return c;
}

const sx = (x: number) => M.left + ((x - geom.xmin) / (geom.xmax - geom.xmin)) * geom.w;
const sy = (y: number) => M.top + ((geom.ymax - y) / (geom.ymax - geom.ymin)) * geom.h;

function ticks(lo: number, hi: number, step: number): number[] {
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9; t += step) out.push(t);
  return out;
}

function marker(ctx: CanvasRenderingContext2D, p: [number, number], kind: "start" | "goal" | "pose" | "contact" | "safe" | "blocked"): void {
  const [x, y] = [sx(p[0]), sy(p[1])];
  ctx.save();
  ctx.lineWidth = 2;
  switch (kind) {
    case "start":
    case "goal":
      ctx.fillStyle = kind === "start" ? "#1e8449" : "#ffffff";
      ctx.strokeStyle = "#1e8449";
      ctx.beginPath();
      ctx.arc(x, y, 6, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      break;
    case "pose":
      ctx.strokeStyle = "#111827";
      ctx.beginPath();
      ctx.arc(x, y, 8, 0, 2 * Math.PI);
      ctx.moveTo(x - 12, y);
      ctx.lineTo(x + 12, y);
      ctx.moveTo(x, y - 12);
      ctx.lineTo(x, y + 12);
      ctx.stroke();
      break;
    case "contact":
      ctx.strokeStyle = "#7b0000";
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.moveTo(x - 7, y - 7);
      ctx.lineTo(x + 7, y + 7);
      ctx.moveTo(x + 7, y - 7);
      ctx.lineTo(x - 7, y + 7);
      ctx.stroke();
      break;
    case "safe":
      ctx.fillStyle = "#1e8449";
      ctx.strokeStyle = "#ffffff";
      ctx.beginPath();
      ctx.arc(x, y, 5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      break;
    case "blocked":
      ctx.strokeStyle = "#a21caf";
      ctx.beginPath();
      ctx.moveTo(x - 4, y - 4);
      ctx.lineTo(x + 4, y + 4);
      ctx.moveTo(x + 4, y - 4);
      ctx.lineTo(x - 4, y + 4);
      ctx.stroke();
      break;
  }
  ctx.restore();
}

export function drawMap(): void {
  const canvas = byId<HTMLCanvasElement>("map");
  const m = state.map;
  const box = canvas.parentElement as HTMLElement;
  const cssW = Math.max(280, box.clientWidth);
  if (!m) {
    const ctx = fitCanvas(canvas, cssW, 200);
    ctx.fillStyle = "#6b7280";
    ctx.font = "14px system-ui, sans-serif";
    ctx.fillText(state.connected ? "waiting for the first road map…" : "no connection to the daemon", 20, 100);
    return;
  }
  const [xmin, xmax, ymin, ymax] = extent(m);
  const w = cssW - M.left - M.right;
  // Equal scale on both axes (degrees are degrees), capped for very tall planes.
  const hgt = Math.min(w * ((ymax - ymin) / (xmax - xmin)), 900);
  geom = { w, h: hgt, xmin, xmax, ymin, ymax };
  const ctx = fitCanvas(canvas, cssW, hgt + M.top + M.bottom);
  ctx.clearRect(0, 0, cssW, hgt + M.top + M.bottom);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(cellsImage(m), M.left, M.top, w, hgt);
  ctx.strokeStyle = "#374151";
  ctx.lineWidth = 1;
  ctx.strokeRect(M.left, M.top, w, hgt);

  // Road map.
  ctx.strokeStyle = "rgba(37, 99, 235, 0.85)";
  ctx.lineWidth = 1.2;
  ctx.beginPath();
  for (let k = 0; k + 3 < m.roads.length; k += 4) {
    ctx.moveTo(sx(m.roads[k]), sy(m.roads[k + 1]));
    ctx.lineTo(sx(m.roads[k + 2]), sy(m.roads[k + 3]));
  }
  ctx.stroke();

  // Axes.
  ctx.fillStyle = "#374151";
  ctx.font = "11px system-ui, sans-serif";
  ctx.textAlign = "center";
  for (const t of ticks(xmin, xmax, 30)) {
    ctx.fillRect(sx(t), M.top + hgt, 1, 4);
    ctx.fillText(`${t}`, sx(t), M.top + hgt + 15);
  }
  ctx.fillText(`${m.xAxis} (deg)`, M.left + w / 2, M.top + hgt + 29);
  ctx.textAlign = "right";
  for (const t of ticks(ymin, ymax, 30)) {
    ctx.fillRect(M.left - 4, sy(t), 4, 1);
    ctx.fillText(`${t}`, M.left - 6, sy(t) + 4);
  }
  ctx.save();
  ctx.translate(11, M.top + hgt / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center";
  ctx.fillText(`${m.yAxis} (deg)`, 0, 0);
  ctx.restore();

  ctx.save();
  ctx.beginPath();
  ctx.rect(M.left, M.top, w, hgt);
  ctx.clip();
  for (const q of state.blocked) marker(ctx, planeOf(m, q), "blocked");

  const ck = state.check;
  if (ck) {
    ctx.strokeStyle = ck.verdict.safe ? "#1e8449" : "#b45309";
    ctx.setLineDash([6, 4]);
    ctx.lineWidth = 2;
    ctx.beginPath();
    const [a, b] = [planeOf(m, ck.from), planeOf(m, ck.to)];
    ctx.moveTo(sx(a[0]), sy(a[1]));
    ctx.lineTo(sx(b[0]), sy(b[1]));
    ctx.stroke();
    ctx.setLineDash([]);
    if (ck.verdict.lastSafePose) marker(ctx, planeOf(m, poseOf(ck.verdict.lastSafePose)), "safe");
    if (ck.verdict.contact?.pose) marker(ctx, planeOf(m, poseOf(ck.verdict.contact.pose)), "contact");
  }

  const p = state.plan;
  if (p && p.response.waypoints.length > 1) {
    ctx.strokeStyle = "#15803d";
    ctx.lineWidth = 3.5;
    ctx.lineJoin = "round";
    ctx.beginPath();
    p.response.waypoints.forEach((wp, k) => {
      const [x, y] = planeOf(m, poseOf(wp));
      if (k === 0) ctx.moveTo(sx(x), sy(y));
      else ctx.lineTo(sx(x), sy(y));
    });
    ctx.stroke();
  }
  if (p) {
    marker(ctx, planeOf(m, p.start), "start");
    marker(ctx, planeOf(m, p.goal), "goal");
  }
  if (state.pendingStart) marker(ctx, planeOf(m, state.pendingStart), "start");
  if (state.pose) marker(ctx, planeOf(m, state.pose), "pose");
  ctx.restore();
}

function planePoint(ev: MouseEvent): [number, number] | null {
  const r = byId<HTMLCanvasElement>("map").getBoundingClientRect();
  const px = ev.clientX - r.left - M.left;
  const py = ev.clientY - r.top - M.top;
  if (px < 0 || py < 0 || px > geom.w || py > geom.h) return null;
  const x = geom.xmin + (px / geom.w) * (geom.xmax - geom.xmin);
  const y = geom.ymax - (py / geom.h) * (geom.ymax - geom.ymin);
  // Snap to the cell centre: the pose the map sampled, whose state the colour shows.
  const m = state.map;
  if (!m) return null;
  const i = Math.min(m.nx - 1, Math.max(0, Math.round((x - m.x0) / m.dx)));
  const j = Math.min(m.ny - 1, Math.max(0, Math.round((y - m.y0) / m.dy)));
  return [m.x0 + i * m.dx, m.y0 + j * m.dy];
}

const STATES = ["free", "collision", "outside the limits"];

function readout(text: string): void {
  fill(byId("map-readout"), text);
}

export function onMapClick(f: (q: Pose, x: number, y: number) => void): void {
  clickHandler = f;
}

/** The CSS-pixel position of a plane point on the map canvas (for tests and tooltips). */
export function mapPixel(x: number, y: number): [number, number] {
  return [sx(x), sy(y)];
}

export function initMap(): void {
  const canvas = byId<HTMLCanvasElement>("map");
  canvas.addEventListener("mousemove", (ev) => {
    const m = state.map;
    const p = planePoint(ev);
    if (!m || !p) return readout("");
    const c = cellAt(m, p[0], p[1]);
    readout(`${m.xAxis} ${deg(p[0])}, ${m.yAxis} ${deg(p[1])} · ${c ? STATES[c.state] : "outside the map"}`);
  });
  canvas.addEventListener("click", (ev) => {
    const m = state.map;
    const p = planePoint(ev);
    if (!m || !p) return;
    clickHandler(poseAt(m, p[0], p[1]), p[0], p[1]);
  });
  for (const t of ["map", "plan", "check", "blocked", "scene", "connection"] as const) on(t, drawMap);
  new ResizeObserver(() => drawMap()).observe(canvas.parentElement as HTMLElement);
  const legend = byId("map-legend");
  fill(
    legend,
    h("span", { class: "sw free" }),
    "free ",
    h("span", { class: "sw coll" }),
    "collision ",
    h("span", { class: "sw lim" }),
    "outside limits ",
    h("span", { class: "sw road" }),
    "road map ",
    h("span", { class: "sw path" }),
    "planned path ",
    h("span", { class: "sw blk" }),
    "newly blocked (dry run)",
  );
}
