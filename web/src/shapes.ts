// Floor outlines of scene bodies (top view, metres) and hit tests.

import type { SceneBody } from "./gen/tasguard/v1/guard_pb";

export type Outline =
  | { kind: "poly"; pts: [number, number][] }
  | { kind: "circle"; c: [number, number]; r: number }
  | { kind: "stadium"; a: [number, number]; b: [number, number]; r: number };

/** The body's top-view outline, and its height range [z0, z1] in metres. */
export function outline(b: SceneBody): { o: Outline; z: [number, number] } | null {
  const s = b.shape;
  switch (s.case) {
    case "box": {
      const c = s.value.center;
      const z = s.value.size;
      if (!c || !z) return null;
      const t = (s.value.yawDeg * Math.PI) / 180;
      const [co, si] = [Math.cos(t), Math.sin(t)];
      const pts: [number, number][] = [
        [-1, -1],
        [1, -1],
        [1, 1],
        [-1, 1],
      ].map(([u, v]) => {
        const [px, py] = [(u * z.xM) / 2, (v * z.yM) / 2];
        return [c.xM + co * px - si * py, c.yM + si * px + co * py];
      });
      return { o: { kind: "poly", pts }, z: [c.zM - z.zM / 2, c.zM + z.zM / 2] };
    }
    case "cylinder": {
      const p = s.value.base;
      if (!p) return null;
      return { o: { kind: "circle", c: [p.xM, p.yM], r: s.value.radiusM }, z: [p.zM, p.zM + s.value.heightM] };
    }
    case "sphere": {
      const p = s.value.center;
      if (!p) return null;
      const r = s.value.radiusM;
      return { o: { kind: "circle", c: [p.xM, p.yM], r }, z: [p.zM - r, p.zM + r] };
    }
    case "capsule": {
      const [a, bb] = [s.value.a, s.value.b];
      if (!a || !bb) return null;
      const r = s.value.radiusM;
      return {
        o: { kind: "stadium", a: [a.xM, a.yM], b: [bb.xM, bb.yM], r },
        z: [Math.min(a.zM, bb.zM) - r, Math.max(a.zM, bb.zM) + r],
      };
    }
    default:
      return null;
  }
}

/** Axis-aligned bounds of an outline: [xmin, ymin, xmax, ymax]. */
export function bounds(o: Outline): [number, number, number, number] {
  switch (o.kind) {
    case "poly": {
      const xs = o.pts.map((p) => p[0]);
      const ys = o.pts.map((p) => p[1]);
      return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
    }
    case "circle":
      return [o.c[0] - o.r, o.c[1] - o.r, o.c[0] + o.r, o.c[1] + o.r];
    case "stadium":
      return [
        Math.min(o.a[0], o.b[0]) - o.r,
        Math.min(o.a[1], o.b[1]) - o.r,
        Math.max(o.a[0], o.b[0]) + o.r,
        Math.max(o.a[1], o.b[1]) + o.r,
      ];
  }
}

function segDist(p: [number, number], a: [number, number], b: [number, number]): number {
  const [dx, dy] = [b[0] - a[0], b[1] - a[1]];
  const l2 = dx * dx + dy * dy;
  const t = l2 === 0 ? 0 : Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2));
  return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

/** True when floor point p (m) lies inside the outline. */
export function contains(o: Outline, p: [number, number]): boolean {
  switch (o.kind) {
    case "circle":
      return Math.hypot(p[0] - o.c[0], p[1] - o.c[1]) <= o.r;
    case "stadium":
      return segDist(p, o.a, o.b) <= o.r;
    case "poly": {
      let inside = false;
      for (let i = 0, j = o.pts.length - 1; i < o.pts.length; j = i++) {
        const [xi, yi] = o.pts[i];
        const [xj, yj] = o.pts[j];
        if (yi > p[1] !== yj > p[1] && p[0] < ((xj - xi) * (p[1] - yi)) / (yj - yi) + xi) inside = !inside;
      }
      return inside;
    }
  }
}

/** Traces the outline as a canvas path, mapping metres to pixels with `t`. */
export function trace(ctx: CanvasRenderingContext2D, o: Outline, t: (x: number, y: number) => [number, number], scale: number): void {
  ctx.beginPath();
  switch (o.kind) {
    case "poly":
      o.pts.forEach(([x, y], k) => {
        const [px, py] = t(x, y);
        if (k === 0) ctx.moveTo(px, py);
        else ctx.lineTo(px, py);
      });
      ctx.closePath();
      break;
    case "circle": {
      const [px, py] = t(o.c[0], o.c[1]);
      ctx.arc(px, py, Math.max(1, o.r * scale), 0, 2 * Math.PI);
      break;
    }
    case "stadium": {
      const [ax, ay] = t(o.a[0], o.a[1]);
      const [bx, by] = t(o.b[0], o.b[1]);
      const ang = Math.atan2(by - ay, bx - ax);
      const r = Math.max(1, o.r * scale);
      ctx.arc(ax, ay, r, ang + Math.PI / 2, ang + (3 * Math.PI) / 2);
      ctx.arc(bx, by, r, ang - Math.PI / 2, ang + Math.PI / 2);
      ctx.closePath();
      break;
    }
  }
}

/** The outline moved by (dx, dy) metres. */
export function shifted(o: Outline, dx: number, dy: number): Outline {
  switch (o.kind) {
    case "poly":
      return { kind: "poly", pts: o.pts.map(([x, y]) => [x + dx, y + dy]) };
    case "circle":
      return { kind: "circle", c: [o.c[0] + dx, o.c[1] + dy], r: o.r };
    case "stadium":
      return { kind: "stadium", a: [o.a[0] + dx, o.a[1] + dy], b: [o.b[0] + dx, o.b[1] + dy], r: o.r };
  }
}
