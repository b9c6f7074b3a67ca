// Poses, angles and numbers as people read them. A pose is six motor angles a1..a6 (deg).

import type { Angles } from "./gen/tasguard/v1/guard_pb";

export type Pose = number[];
export const AXES = ["a1", "a2", "a3", "a4", "a5", "a6"] as const;
export type AxisName = (typeof AXES)[number];

export function axisIndex(name: string): number {
  return AXES.indexOf(name as AxisName);
}

export interface AnglesInit {
  a1Deg?: number;
  a2Deg?: number;
  a3Deg?: number;
  a4Deg?: number;
  a5Deg?: number;
  a6Deg?: number;
}
const KEYS = ["a1Deg", "a2Deg", "a3Deg", "a4Deg", "a5Deg", "a6Deg"] as const;

/** Angles message fields for a pose (NaN axes are left unset = hold / current). */
export function anglesOf(p: Pose): AnglesInit {
  const out: AnglesInit = {};
  p.forEach((v, i) => {
    if (Number.isFinite(v)) out[KEYS[i]] = v;
  });
  return out;
}

/** A pose from an Angles message (unset axes NaN). */
export function poseOf(a: Angles | undefined): Pose {
  if (!a) return [NaN, NaN, NaN, NaN, NaN, NaN];
  return [a.a1Deg, a.a2Deg, a.a3Deg, a.a4Deg, a.a5Deg, a.a6Deg].map((v) => (v === undefined ? NaN : v));
}

/** A number with fixed decimals, or an en dash when not finite. */
export function num(x: number | undefined, d = 2): string {
  return x === undefined || !Number.isFinite(x) ? "–" : x.toFixed(d);
}

export function deg(x: number | undefined, d = 2): string {
  return `${num(x, d)}°`;
}

export function metres(x: number | undefined): string {
  if (x === undefined || !Number.isFinite(x)) return "–";
  const mm = Math.abs(x * 1000);
  if (mm === 0) return "0 mm";
  if (mm < 10) return `${(x * 1000).toFixed(2)} mm`;
  return mm < 1000 ? `${(x * 1000).toFixed(0)} mm` : `${x.toFixed(3)} m`;
}

export function seconds(x: number | undefined): string {
  if (x === undefined || !Number.isFinite(x)) return "–";
  if (x < 120) return `${x.toFixed(1)} s`;
  return `${Math.floor(x / 60)} min ${Math.round(x % 60)} s`;
}

/** "a4 −60.00°, a2 80.00°" for the plane axes, or all six. */
export function poseText(p: Pose, axes: readonly string[] = AXES): string {
  return axes.map((a) => `${a} ${deg(p[axisIndex(a)])}`).join(", ");
}

export function age(s: number): string {
  if (!Number.isFinite(s)) return "–";
  if (s < 90) return `${Math.round(s)} s`;
  if (s < 5400) return `${Math.round(s / 60)} min`;
  return `${(s / 3600).toFixed(1)} h`;
}
