// The plan panel: two map clicks (or typed poses, or h k l E) → PlanPath. The path is drawn
// on the map with the verdict of every segment (ValidateMoves), travel time and clearance;
// the NICOS / NOMAD / SICS texts are PlanPath's own, ready to copy.

import { guard, errorText } from "./client";
import { byId, copyText, fill, h, numField, numValue } from "./dom";
import { anglesOf, deg, metres, num, poseOf, poseText, seconds, type Pose } from "./format";
import { ExportFormat, MotionMode, PlanOutcome, Strategy, type PlanPathResponse, type Verdict } from "./gen/tasguard/v1/guard_pb";
import { planeOf, poseAt } from "./mapmodel";
import { emit, state } from "./state";

const FORMATS: [string, ExportFormat][] = [
  ["NICOS", ExportFormat.NICOS],
  ["NOMAD", ExportFormat.NOMAD],
  ["SICS", ExportFormat.SICS],
];
let shownFormat = "NICOS";

type Where = { case: "angles"; value: ReturnType<typeof anglesOf> } | { case: "hkle"; value: { h: number; k: number; l: number; energyMev: number } };

function options(): { strategy: Strategy; mode: MotionMode } {
  const strategy = byId<HTMLSelectElement>("plan-strategy").value === "clearance" ? Strategy.CLEARANCE : Strategy.SHORTEST;
  const mode = Number(byId<HTMLSelectElement>("plan-mode").value) as MotionMode;
  return { strategy, mode };
}

/** Plans between two full poses (map clicks) or typed positions; draws the result. */
export async function plan(start: Where, goal: Where): Promise<void> {
  const t0 = performance.now();
  const { strategy, mode } = options();
  const req = (exportFormat: ExportFormat) =>
    guard.planPath({ start: { kind: start }, goal: { kind: goal }, strategy, mode, exportFormat });
  fill(byId("plan-result"), h("p", { class: "muted" }, "planning…"));
  let r: PlanPathResponse;
  try {
    r = await req(ExportFormat.NICOS);
  } catch (e) {
    fill(byId("plan-result"), h("p", { class: "error", id: "plan-error" }, errorText(e)));
    return;
  }
  const wp = r.waypoints.map(poseOf);
  const sPose = start.case === "angles" ? poseFrom(start.value) : (wp[0] ?? []);
  const gPose = goal.case === "angles" ? poseFrom(goal.value) : (wp[wp.length - 1] ?? []);
  state.plan = { start: sPose, goal: gPose, response: r, exports: { NICOS: r.exportText }, roundTripMs: 0 };
  state.check = undefined;
  emit("plan");
  state.plan.roundTripMs = performance.now() - t0;
  render();
  // The NOMAD and SICS texts once the path is drawn, so that the NICOS plan (the one
  // drawn) is not planned beside them.
  try {
    const others = await Promise.all(FORMATS.slice(1).map(([, f]) => req(f)));
    others.forEach((o, k) => {
      if (state.plan?.response === r) state.plan.exports[FORMATS[k + 1][0]] = o.exportText;
    });
    render();
  } catch (e) {
    fill(byId("plan-exports-error"), errorText(e));
  }
  void segmentVerdicts(r, mode);
}

function poseFrom(a: ReturnType<typeof anglesOf>): Pose {
  return [a.a1Deg, a.a2Deg, a.a3Deg, a.a4Deg, a.a5Deg, a.a6Deg].map((v) => v ?? NaN);
}

/** Re-checks every segment with ValidateMoves; the verdicts are listed under the plan. */
async function segmentVerdicts(r: PlanPathResponse, mode: MotionMode): Promise<void> {
  if (r.waypoints.length < 2) return;
  const commands = r.waypoints.slice(1).map((to, k) => ({ start: r.waypoints[k], target: to, mode }));
  try {
    const v = await guard.validateMoves({ commands });
    segments = { of: r, verdicts: v.verdicts, error: "" };
  } catch (e) {
    segments = { of: r, verdicts: [], error: errorText(e) };
  }
  render();
}

let segments: { of: PlanPathResponse; verdicts: Verdict[]; error: string } | null = null;

function segmentTable(r: PlanPathResponse): HTMLElement | string {
  if (!segments || segments.of !== r) return "";
  if (segments.error) return h("p", { class: "error" }, segments.error);
  return h(
    "table",
    { class: "data" },
    h("thead", {}, h("tr", {}, h("th", {}, "segment"), h("th", {}, "verdict"), h("th", {}, "time"), h("th", {}, "min clearance"))),
    h(
      "tbody",
      {},
      ...segments.verdicts.map((vd, k) =>
        h(
          "tr",
          {},
          h("td", {}, `${k + 1}`),
          h("td", { class: vd.safe ? "ok-text" : "bad-text" }, vd.safe ? "safe" : vd.reason),
          h("td", {}, seconds(vd.durationS)),
          h("td", {}, metres(vd.minClearanceM)),
        ),
      ),
    ),
  );
}

const OUTCOMES: Record<number, string> = {
  [PlanOutcome.FOUND]: "path found",
  [PlanOutcome.START_BLOCKED]: "start blocked",
  [PlanOutcome.GOAL_BLOCKED]: "goal blocked",
  [PlanOutcome.NO_PATH]: "no path",
  [PlanOutcome.UNDECIDED]: "undecided: stopped before a verified path",
};

function render(): void {
  const p = state.plan;
  const el = byId("plan-result");
  if (!p) return fill(el);
  const r = p.response;
  const found = r.outcome === PlanOutcome.FOUND;
  const m = state.map;
  const axes = m ? [m.xAxis, m.yAxis] : undefined;
  const text = p.exports[shownFormat] ?? "";
  const area = h("textarea", { id: "export-text", readonly: true, rows: 4, spellcheck: "false" }, text);
  fill(
    el,
    h(
      "div",
      { class: "result-head" },
      h("span", { id: "plan-outcome", class: `pill ${found ? "ok" : "bad"}` }, OUTCOMES[r.outcome] ?? "unknown"),
      h("span", { class: "muted", id: "plan-ms" }, `answered in ${num(p.roundTripMs, 1)} ms`),
    ),
    h("p", { id: "plan-reason" }, r.reason),
    h(
      "dl",
      { class: "facts", id: "plan-facts", dataset: { start: JSON.stringify(p.start), goal: JSON.stringify(p.goal) } },
      h("dt", {}, "from"),
      h("dd", {}, poseText(p.start, axes)),
      h("dt", {}, "to"),
      h("dd", {}, poseText(p.goal, axes)),
      h("dt", {}, "travel time"),
      h("dd", { id: "plan-time" }, found ? seconds(r.travelTimeS) : "–"),
      h("dt", {}, "length"),
      h("dd", {}, found ? deg(r.lengthDeg, 1) : "–"),
      h("dt", {}, "clearance"),
      h("dd", { id: "plan-clearance" }, found ? `${metres(r.minClearanceM)} between bodies, ${deg(r.minClearanceDeg, 1)} in the plane` : "–"),
      h("dt", {}, "waypoints"),
      h("dd", {}, found ? `${r.waypoints.length}${r.direct ? " (direct move)" : ""}` : "–"),
      h("dt", {}, "checked against"),
      h("dd", {}, `obstacles v${r.versions?.obstaclesVersion ?? 0n}, road map v${r.versions?.roadmapVersion ?? 0n}`),
    ),
    found
      ? h(
          "div",
          { class: "exports" },
          h(
            "div",
            { class: "seg" },
            ...FORMATS.map(([name]) =>
              h(
                "button",
                {
                  class: name === shownFormat ? "small on" : "small",
                  id: `export-${name.toLowerCase()}`,
                  onclick: () => {
                    shownFormat = name;
                    render();
                  },
                },
                name,
              ),
            ),
            h(
              "button",
              {
                class: "small primary",
                id: "export-copy",
                onclick: async (ev: Event) => {
                  const ok = await copyText(area.value, area);
                  (ev.target as HTMLButtonElement).textContent = ok ? "Copied" : "Selected: press Ctrl+C";
                },
              },
              "Copy",
            ),
          ),
          area,
          h("p", { class: "error", id: "plan-exports-error" }),
          h(
            "div",
            { class: "seg" },
            h("button", { class: "small", onclick: () => showPose(p.start) }, "Show start"),
            h("button", { class: "small", onclick: () => showPose(p.goal) }, "Show goal"),
            h("button", { class: "small", id: "plan-to-check", onclick: () => window.dispatchEvent(new CustomEvent("tasguard-check", { detail: { from: p.start, to: p.goal } })) }, "Check the direct move"),
          ),
        )
      : "",
    h("div", { id: "plan-segments" }, segmentTable(r)),
  );
}

let showPose: (q: Pose) => void = () => {};

export function initPlan(show: (q: Pose) => void): void {
  showPose = show;
  const form = byId("plan-form");
  fill(
    form,
    h(
      "div",
      { class: "row" },
      h("label", { class: "field" }, h("span", {}, "give"), h("select", { id: "plan-input" }, h("option", { value: "angles" }, "angles"), h("option", { value: "hkle" }, "h k l E"))),
      h("label", { class: "field" }, h("span", {}, "strategy"), h("select", { id: "plan-strategy" }, h("option", { value: "shortest" }, "shortest"), h("option", { value: "clearance" }, "wide berths"))),
      h(
        "label",
        { class: "field" },
        h("span", {}, "motors"),
        h("select", { id: "plan-mode" }, h("option", { value: String(MotionMode.SIMULTANEOUS) }, "simultaneous"), h("option", { value: String(MotionMode.SEQUENTIAL) }, "one after another"), h("option", { value: String(MotionMode.LINEAR) }, "linear")),
      ),
    ),
    h("div", { class: "row", id: "plan-typed" }),
    h("div", { class: "row" }, h("button", { id: "plan-go", class: "primary", onclick: () => void fromForm() }, "Plan"), h("span", { class: "muted" }, "or click the start, then the goal on the map")),
  );
  byId("plan-input").addEventListener("change", typedFields);
  typedFields();
}

function typedFields(): void {
  const m = state.map;
  const [x, y] = m ? [m.xAxis, m.yAxis] : ["a4", "a2"];
  const hk = byId<HTMLSelectElement>("plan-input").value === "hkle";
  const side = (id: string, label: string) =>
    h(
      "fieldset",
      {},
      h("legend", {}, label),
      ...(hk
        ? [numField(`${id}-h`, "h", ""), numField(`${id}-k`, "k", ""), numField(`${id}-l`, "l", ""), numField(`${id}-e`, "E (meV)", "")]
        : [numField(`${id}-x`, `${x} (deg)`, ""), numField(`${id}-y`, `${y} (deg)`, "")]),
    );
  fill(byId("plan-typed"), side("plan-start", "start"), side("plan-goal", "goal"));
}

function fromForm(): Promise<void> {
  const m = state.map;
  const hk = byId<HTMLSelectElement>("plan-input").value === "hkle";
  const where = (id: string): Where | null => {
    if (hk) {
      const v = ["h", "k", "l", "e"].map((k) => numValue(`${id}-${k}`));
      if (v.some((x) => !Number.isFinite(x))) return null;
      return { case: "hkle", value: { h: v[0], k: v[1], l: v[2], energyMev: v[3] } };
    }
    const [x, y] = [numValue(`${id}-x`), numValue(`${id}-y`)];
    if (!m || !Number.isFinite(x) || !Number.isFinite(y)) return null;
    return { case: "angles", value: anglesOf(poseAt(m, x, y)) };
  };
  const [s, g] = [where("plan-start"), where("plan-goal")];
  if (!s || !g) {
    fill(byId("plan-result"), h("p", { class: "error" }, "Give numbers for every start and goal field."));
    return Promise.resolve();
  }
  return plan(s, g);
}

/** Fills the typed fields from two poses (after map clicks). */
export function planPoses(a: Pose, b: Pose): Promise<void> {
  const m = state.map;
  if (m && byId<HTMLSelectElement>("plan-input").value === "angles") {
    const [ax, ay] = planeOf(m, a);
    const [bx, by] = planeOf(m, b);
    byId<HTMLInputElement>("plan-start-x").value = String(ax);
    byId<HTMLInputElement>("plan-start-y").value = String(ay);
    byId<HTMLInputElement>("plan-goal-x").value = String(bx);
    byId<HTMLInputElement>("plan-goal-y").value = String(by);
  }
  return plan({ case: "angles", value: anglesOf(a) }, { case: "angles", value: anglesOf(b) });
}
