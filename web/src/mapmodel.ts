// The configuration-space map from GetMap: cells decoded, plane geometry, cell poses.

import type { GetMapResponse } from "./gen/tasguard/v1/guard_pb";
import { axisIndex, poseOf, type Pose } from "./format";

export const FREE = 0;
export const COLLISION = 1;
export const LIMITS = 2;

export interface MapModel {
  xAxis: string;
  yAxis: string;
  x0: number;
  dx: number;
  nx: number;
  y0: number;
  dy: number;
  ny: number;
  /** Cell states, row by row (j = 0 first). */
  cells: Uint8Array;
  /** x1, y1, x2, y2 per road-map edge. */
  roads: number[];
  base: Pose;
  a3FollowsA4: boolean;
  minClearanceDeg: number;
  /** Obstacle version the cells were computed from. */
  obstaclesVersion: bigint;
  roadmapVersion: bigint;
}

export function decodeMap(m: GetMapResponse): MapModel {
  const n = m.nx * m.ny;
  const cells = new Uint8Array(n);
  let k = 0;
  for (let r = 0; r + 1 < m.cellRuns.length; r += 2) {
    const state = m.cellRuns[r];
    const count = m.cellRuns[r + 1];
    if (k + count > n) throw new Error(`map runs exceed ${m.nx} × ${m.ny} cells`);
    cells.fill(state, k, k + count);
    k += count;
  }
  if (k !== n) throw new Error(`map runs cover ${k} of ${n} cells`);
  return {
    xAxis: m.xAxis,
    yAxis: m.yAxis,
    x0: m.x0Deg,
    dx: m.dxDeg,
    nx: m.nx,
    y0: m.y0Deg,
    dy: m.dyDeg,
    ny: m.ny,
    cells,
    roads: m.roadSegmentsDeg,
    base: poseOf(m.basePose),
    a3FollowsA4: m.a3FollowsA4,
    minClearanceDeg: m.minClearanceDeg,
    obstaclesVersion: m.versions?.roadmapObstaclesVersion ?? 0n,
    roadmapVersion: m.versions?.roadmapVersion ?? 0n,
  };
}

/** The plane's extent in degrees: [xmin, xmax, ymin, ymax] (cell edges). */
export function extent(m: MapModel): [number, number, number, number] {
  return [m.x0 - m.dx / 2, m.x0 + (m.nx - 0.5) * m.dx, m.y0 - m.dy / 2, m.y0 + (m.ny - 0.5) * m.dy];
}

/** The cell containing plane point (x, y), or null outside the map. */
export function cellAt(m: MapModel, x: number, y: number): { i: number; j: number; state: number } | null {
  const i = Math.round((x - m.x0) / m.dx);
  const j = Math.round((y - m.y0) / m.dy);
  if (i < 0 || j < 0 || i >= m.nx || j >= m.ny) return null;
  return { i, j, state: m.cells[j * m.nx + i] };
}

/** The full pose the planner samples at plane point (x, y) (as the daemon's PlaneSpec). */
export function poseAt(m: MapModel, x: number, y: number): Pose {
  const q = m.base.slice();
  q[axisIndex(m.xAxis)] = x;
  q[axisIndex(m.yAxis)] = y;
  if (m.a3FollowsA4) q[2] = 0.5 * x;
  q[0] = 0.5 * q[1];
  q[4] = 0.5 * q[5];
  return q;
}

/** The plane point of a pose. */
export function planeOf(m: MapModel, q: Pose): [number, number] {
  return [q[axisIndex(m.xAxis)], q[axisIndex(m.yAxis)]];
}

/** Free cell centres on a lattice of about `target` points: probe poses for dry runs. */
export function probeLattice(m: MapModel, target = 600): Pose[] {
  const free: [number, number][] = [];
  const stride = Math.max(1, Math.round(Math.sqrt((m.nx * m.ny) / target)));
  for (let j = Math.floor(stride / 2); j < m.ny; j += stride) {
    for (let i = Math.floor(stride / 2); i < m.nx; i += stride) {
      if (m.cells[j * m.nx + i] === FREE) free.push([m.x0 + i * m.dx, m.y0 + j * m.dy]);
    }
  }
  return free.map(([x, y]) => poseAt(m, x, y));
}
