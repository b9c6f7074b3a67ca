// The check-a-move panel: from / to / speeds / mode → ValidateMove. The verdict, the first
// contact (bodies in red, the contact point) and the last safe pose (green ghost) are drawn
// in the floor, 3-D and map views.

import { guard, errorText } from "./client";
import { byId, fill, h, numField, numValue } from "./dom";
import { AXES, anglesOf, metres, num, poseOf, poseText, seconds, type Pose } from "./format";
import { MotionMode, Outcome, type GetSceneResponse } from "./gen/tasguard/v1/guard_pb";
import { emit, state } from "./state";

function poseFields(prefix: string, q?: Pose): HTMLElement[] {
  return AXES.map((a, i) => numField(`${prefix}-${a}`, a, q && Number.isFinite(q[i]) ? Math.round(q[i] * 1000) / 1000 : ""));
}

function readPose(prefix: string): Pose {
  return AXES.map((a) => numValue(`${prefix}-${a}`));
}

export function setCheckPoses(from: Pose, to: Pose): void {
  AXES.forEach((a, i) => {
    byId<HTMLInputElement>(`check-from-${a}`).value = Number.isFinite(from[i]) ? String(Math.round(from[i] * 1000) / 1000) : "";
    byId<HTMLInputElement>(`check-to-${a}`).value = Number.isFinite(to[i]) ? String(Math.round(to[i] * 1000) / 1000) : "";
  });
}

/** Marks the named bodies as touching (the sweep's contact is within the tolerance, which a
 * pose check may count as just apart) and keeps the contact point of that pair. */
function markContact(s: GetSceneResponse, names: string[]): GetSceneResponse {
  for (const b of s.bodies) if (names.includes(b.name)) b.inContact = true;
  if (s.contacts.length === 0 && s.closest && names.includes(s.closest.a) && names.includes(s.closest.b)) {
    s.contacts.push(s.closest);
  }
  return s;
}

export async function check(): Promise<void> {
  const from = readPose("check-from");
  const to = readPose("check-to");
  const speeds = readPose("check-speed");
  const mode = Number(byId<HTMLSelectElement>("check-mode").value) as MotionMode;
  const order = byId<HTMLInputElement>("check-order")
    .value.split(/[\s,]+/)
    .filter((s) => s !== "");
  const el = byId("check-result");
  fill(el, h("p", { class: "muted" }, "checking…"));
  try {
    const r = await guard.validateMove({
      command: {
        start: anglesOf(from),
        target: anglesOf(to),
        mode,
        order,
        speedsDegPerS: anglesOf(speeds),
        ignoreAcceleration: byId<HTMLInputElement>("check-noaccel").checked,
      },
    });
    const v = r.verdict;
    if (!v) throw new Error("the daemon sent no verdict");
    const c = v.contact;
    const [contactScene, safeScene] = await Promise.all([
      c?.pose ? guard.getScene({ pose: c.pose }).then((s) => markContact(s, c.bodies)) : Promise.resolve(undefined),
      !v.safe && v.lastSafePose ? guard.getScene({ pose: v.lastSafePose }) : Promise.resolve(undefined),
    ]);
    state.check = { from, to, verdict: v, contactScene, safeScene };
    if (v.safe) {
      state.pose = to.map((x, i) => (Number.isFinite(x) ? x : (state.scene ? poseOf(state.scene.pose)[i] : NaN)));
      emit("check");
      window.dispatchEvent(new CustomEvent("tasguard-show", { detail: state.pose }));
    } else {
      emit("check");
      emit("scene");
    }
    const label = v.safe
      ? "SAFE"
      : v.outcome === Outcome.START_IN_COLLISION
        ? "START IN COLLISION"
        : v.outcome === Outcome.UNDECIDED
          ? "UNDECIDED (NOT SAFE)"
          : "CONTACT";
    fill(
      el,
      h("div", { class: "result-head" }, h("span", { id: "check-verdict", class: `pill ${v.safe ? "ok" : "bad"}` }, label)),
      h("p", { id: "check-reason" }, v.reason),
      h(
        "dl",
        { class: "facts" },
        h("dt", {}, "duration"),
        h("dd", {}, seconds(v.durationS)),
        h("dt", {}, "min clearance"),
        h("dd", {}, metres(v.minClearanceM)),
        ...(c
          ? [
              h("dt", {}, "first contact"),
              h("dd", { id: "check-contact" }, `${c.bodies.join(" ↔ ")} after ${seconds(c.timeS)} (${num(100 * c.fraction, 1)} % of the move)`),
              h("dt", {}, "contact pose"),
              h("dd", {}, poseText(poseOf(c.pose))),
              h("dt", {}, "last safe pose"),
              h("dd", { id: "check-last-safe" }, `${poseText(poseOf(v.lastSafePose))} at ${seconds(v.lastSafeTimeS)}`),
            ]
          : []),
        h("dt", {}, "tolerance"),
        h("dd", {}, metres(v.toleranceM)),
        h("dt", {}, "checked against"),
        h("dd", {}, `obstacles v${r.versions?.obstaclesVersion ?? 0n}`),
      ),
      !v.safe ? h("p", { class: "muted" }, "Floor and 3-D views: the pose at first contact (touching bodies red, contact ⊗) and the last safe pose (green dashed).") : "",
    );
  } catch (e) {
    state.check = undefined;
    emit("check");
    fill(el, h("p", { class: "error", id: "check-error" }, errorText(e)));
  }
}

export function initCheck(): void {
  fill(
    byId("check-form"),
    h("fieldset", {}, h("legend", {}, "from (empty: current pose)"), ...poseFields("check-from")),
    h("fieldset", {}, h("legend", {}, "to (empty: hold)"), ...poseFields("check-to")),
    h("fieldset", {}, h("legend", {}, "speeds, deg/s (empty: configured)"), ...poseFields("check-speed")),
    h(
      "div",
      { class: "row" },
      h(
        "label",
        { class: "field" },
        h("span", {}, "motors"),
        h("select", { id: "check-mode" }, h("option", { value: String(MotionMode.SIMULTANEOUS) }, "simultaneous"), h("option", { value: String(MotionMode.SEQUENTIAL) }, "one after another"), h("option", { value: String(MotionMode.LINEAR) }, "linear")),
      ),
      h("label", { class: "field" }, h("span", {}, "order (sequential)"), h("input", { id: "check-order", placeholder: "e.g. a4 a2" })),
      h("label", { class: "check" }, h("input", { id: "check-noaccel", type: "checkbox" }), " constant speed"),
      h("button", { id: "check-go", class: "primary", onclick: () => void check() }, "Check move"),
      h(
        "button",
        {
          class: "small",
          onclick: () => {
            const p = state.plan;
            if (p) setCheckPoses(p.start, p.goal);
          },
        },
        "Use plan start → goal",
      ),
    ),
  );
  window.addEventListener("tasguard-check", (ev) => {
    const d = (ev as CustomEvent<{ from: Pose; to: Pose }>).detail;
    setCheckPoses(d.from, d.to);
    window.dispatchEvent(new CustomEvent("tasguard-tab", { detail: "check" }));
    void check();
  });
}

