// Shared page state and a small event bus between the views.

import type {
  GetObstaclesResponse,
  GetSceneResponse,
  GetStatusResponse,
  SceneBody,
  PlanPathResponse,
  Verdict,
} from "./gen/tasguard/v1/guard_pb";
import type { MapModel } from "./mapmodel";
import type { Pose } from "./format";

/** A planned path as the page shows it. */
export interface PlanShown {
  start: Pose;
  goal: Pose;
  response: PlanPathResponse;
  /** Export texts by format name (NICOS, NOMAD, SICS). */
  exports: Record<string, string>;
  /** Milliseconds from the click to the drawn path. */
  roundTripMs: number;
}

/** A checked move as the page shows it. */
export interface CheckShown {
  from: Pose;
  to: Pose;
  verdict: Verdict;
  /** The scene at the first contact (bodies in contact red), if any. */
  contactScene?: GetSceneResponse;
  /** The scene at the last safe pose, drawn as a ghost. */
  safeScene?: GetSceneResponse;
}

export interface State {
  connected: boolean;
  status?: GetStatusResponse;
  /** When `status` arrived (ms, performance clock), for the map age. */
  statusAt: number;
  map?: MapModel;
  obstacles?: GetObstaclesResponse;
  /** The pose shown in the floor and 3-D views. */
  pose?: Pose;
  scene?: GetSceneResponse;
  /** Plan clicks: the first point waits for the second. */
  pendingStart?: Pose;
  plan?: PlanShown;
  check?: CheckShown;
  /** Dry run: probe poses that would become blocked. */
  blocked: Pose[];
  /** A proposed obstacle edit drawn in the floor view before it is applied. */
  preview?: { name: string; dx: number; dy: number };
  /** Obstacles a pending add / replace would put on the floor (drawn dashed). */
  proposed: SceneBody[];
  selected?: string;
}

export const state: State = { connected: false, statusAt: 0, blocked: [], proposed: [] };

export type Topic =
  | "status"
  | "connection"
  | "map" // the page has a new map (drawn from state.map)
  | "rebuilt" // the daemon finished (or failed) a rebuild: fetch the map again
  | "obstacles"
  | "scene"
  | "plan"
  | "check"
  | "blocked"
  | "selected"
  | "audit"
  | "changed";

const bus = new EventTarget();

export function emit(t: Topic): void {
  bus.dispatchEvent(new Event(t));
}

export function on(t: Topic, f: () => void): void {
  bus.addEventListener(t, f);
}
