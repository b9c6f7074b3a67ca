// The operator console: wiring of the views. Everything the page shows comes from
// tasguard.v1.GuardService over gRPC-web on this page's own origin.

import { errorText, guard } from "./client";
import { byId, fill, h } from "./dom";
import { anglesOf, metres, poseOf, poseText, type Pose } from "./format";
import { decodeMap } from "./mapmodel";
import { drawMap, initMap, mapPixel, onMapClick } from "./mapview";
import { drawFloor, floorPixel, floorZoom, initFloor, onObstacleDrag, shownScene } from "./floor";
import { initPlan, planPoses } from "./plan";
import { initCheck } from "./check";
import { initObstacles, proposeMove } from "./obstacles";
import { initAudit, loadAudit } from "./audit";
import { startStatus } from "./status";
import { emit, on, state } from "./state";

async function loadMap(): Promise<void> {
  try {
    state.map = decodeMap(await guard.getMap({}));
    fill(byId("map-error"));
    emit("map");
  } catch (e) {
    fill(byId("map-error"), errorText(e));
  }
}

async function loadObstacles(): Promise<void> {
  try {
    state.obstacles = await guard.getObstacles({});
    emit("obstacles");
  } catch (e) {
    fill(byId("obst-list"), h("p", { class: "error" }, errorText(e)));
  }
}

let sceneSeq = 0;

/** Shows a pose (or the instrument's current pose) in the floor and 3-D views. */
async function showPose(q?: Pose): Promise<void> {
  const seq = ++sceneSeq;
  try {
    const s = await guard.getScene({ pose: q ? anglesOf(q) : undefined });
    if (seq !== sceneSeq) return;
    state.scene = s;
    state.pose = poseOf(s.pose);
    emit("scene");
  } catch (e) {
    fill(byId("scene-readout"), h("span", { class: "error" }, errorText(e)));
  }
}

function sceneReadout(): void {
  const s = shownScene();
  if (!s) return;
  const q = poseOf(s.pose);
  const touching = s.contacts.map((c) => `${c.a} ↔ ${c.b}`);
  fill(
    byId("scene-readout"),
    h("div", { id: "scene-pose" }, h("b", {}, state.check?.contactScene ? "at first contact: " : "pose: "), poseText(q)),
    touching.length
      ? h("div", { class: "bad-text", id: "scene-contacts" }, `touching: ${touching.join(", ")}`)
      : h("div", { class: "ok-text" }, `no contact · clearance ${metres(s.clearanceM)}${s.closest ? ` (${s.closest.a} ↔ ${s.closest.b})` : ""}`),
    ...s.limitViolations.map((v) => h("div", { class: "warn-text" }, v)),
  );
}

function tabs(): void {
  const show = (name: string) => {
    for (const b of document.querySelectorAll<HTMLButtonElement>("#tabs button")) b.classList.toggle("on", b.dataset.tab === name);
    for (const p of document.querySelectorAll<HTMLElement>(".tab")) p.hidden = p.id !== `tab-${name}`;
    if (name === "audit") void loadAudit();
  };
  for (const b of document.querySelectorAll<HTMLButtonElement>("#tabs button")) b.addEventListener("click", () => show(b.dataset.tab ?? "plan"));
  window.addEventListener("tasguard-tab", (ev) => show((ev as CustomEvent<string>).detail));
  show("plan");
}

type View3d = typeof import("./view3d.js");
let view3d: View3d | null = null;
let threeOn = false;

async function draw3d(): Promise<void> {
  if (!threeOn) return;
  const s = shownScene();
  if (!s) return;
  try {
    // The 3-D view (three.js) is a second bundle, loaded when first asked for.
    view3d = view3d ?? ((await import(/* @vite-ignore */ "./view3d.js")) as View3d);
    view3d.show(byId("view3d"), s, state.check?.safeScene);
  } catch (e) {
    fill(byId("view3d"), h("p", { class: "error" }, `3-D view: ${errorText(e)}`));
  }
}

function viewToggle(): void {
  const set = (three: boolean) => {
    threeOn = three;
    byId("view-floor").classList.toggle("on", !three);
    byId("view-3d").classList.toggle("on", three);
    byId("floor").hidden = three;
    byId("floor-zoom").hidden = three;
    byId("view3d").hidden = !three;
    if (three) void draw3d();
    else drawFloor();
  };
  byId("view-floor").addEventListener("click", () => set(false));
  byId("view-3d").addEventListener("click", () => set(true));
}

function main(): void {
  initMap();
  initFloor();
  initPlan((q) => void showPose(q));
  initCheck();
  initObstacles();
  initAudit();
  tabs();
  viewToggle();
  on("scene", sceneReadout);
  on("check", sceneReadout);
  on("scene", () => void draw3d());
  on("check", () => void draw3d());
  on("rebuilt", () => void loadMap());
  on("changed", () => {
    void loadObstacles();
    void showPose(state.pose);
  });
  on("connection", () => {
    if (!state.connected) return;
    void loadMap();
    void loadObstacles();
    void showPose(state.pose);
    void loadAudit();
  });
  window.addEventListener("tasguard-show", (ev) => void showPose((ev as CustomEvent<Pose>).detail));
  onMapClick((q) => {
    state.check = undefined;
    if (!state.pendingStart) {
      state.pendingStart = q;
      state.plan = undefined;
      fill(byId("map-hint"), "start set: now click the goal");
      emit("plan");
      void showPose(q);
    } else {
      const a = state.pendingStart;
      state.pendingStart = undefined;
      fill(byId("map-hint"), "click a new start to plan again");
      void planPoses(a, q);
      void showPose(q);
    }
  });
  onObstacleDrag((name, dx, dy) => {
    window.dispatchEvent(new CustomEvent("tasguard-tab", { detail: "obstacles" }));
    proposeMove(name, dx, dy);
  });
  startStatus();
  drawMap();
  drawFloor();
  // Read-only hooks for the browser tests (no state can be changed through them).
  Object.defineProperty(window, "__tasguard", {
    value: Object.freeze({
      mapPixel,
      floorPixel,
      floorZoom,
      plan: () => state.plan,
      map: () => state.map,
      scene: () => shownScene(),
      blocked: () => state.blocked,
      check: () => state.check,
    }),
  });
}

main();
