// Every obstacle edit is a dry run first (validate_only with probe poses: the page shows
// which poses become blocked), then applied with expected_etag. A conflict shows the other
// change (from the audit log) and asks again.

import { Code, codeOf, errorText, guard, hasToken } from "./client";
import { byId, fill, h } from "./dom";
import { poseText, type Pose } from "./format";
import type { MessageInitShape } from "@bufbuild/protobuf";
import type { ObstacleOpSchema, SceneBody } from "./gen/tasguard/v1/guard_pb";
import { probeLattice } from "./mapmodel";
import { emit, state } from "./state";

export type OpInit = MessageInitShape<typeof ObstacleOpSchema>;

interface Proposal {
  ops: OpInit[];
  summary: string;
  probes: Pose[];
  /** The etag the dry run was computed against; Apply sends it as expected_etag. */
  etag?: string;
}

let current: Proposal | null = null;

function currentEtag(): string {
  return state.obstacles?.versions?.obstaclesEtag ?? "";
}

function probes(): Pose[] {
  const out = state.map ? probeLattice(state.map, 600) : [];
  for (const q of [state.pose, state.plan?.start, state.plan?.goal]) if (q) out.push(q);
  return out;
}

function box(): HTMLElement {
  return byId("edit-flow");
}

function refusal(e: unknown): HTMLElement {
  const code = codeOf(e);
  const hint =
    code === Code.Unauthenticated || code === Code.PermissionDenied
      ? hasToken()
        ? "The daemon refused this token. Lock, then unlock with the right token (top right)."
        : "Edits need the bearer token: type it into the field at the top right and press Unlock edits."
      : "";
  return h("div", { class: "error", id: "edit-error" }, h("p", {}, `Refused: ${errorText(e)}`), hint ? h("p", {}, hint) : "");
}

/** Starts an edit: shows it and runs the dry run at once. */
export async function propose(ops: OpInit[], summary: string): Promise<void> {
  current = { ops, summary, probes: probes() };
  // Draw what would stand on the floor (the init objects have the scene shapes' fields).
  state.proposed = ops
    .map((o) => (o.op?.case === "add" ? o.op.value : o.op?.case === "replace" ? o.op.value.obstacle : undefined))
    .filter((o) => o !== undefined)
    .map((o) => ({ name: o.name ?? "", frame: "floor", obstacle: true, paddingM: o.paddingM ?? 0, shape: o.shape }) as unknown as SceneBody);
  emit("scene");
  await dryRun();
}

async function dryRun(): Promise<void> {
  const p = current;
  if (!p) return;
  p.etag = currentEtag();
  fill(box(), h("h3", {}, p.summary), h("p", { class: "muted" }, `dry run against obstacles ${p.etag.slice(0, 8)} with ${p.probes.length} probe poses…`));
  box().hidden = false;
  try {
    const r = await guard.updateObstacles({
      ops: p.ops,
      validateOnly: true,
      expectedEtag: p.etag,
      probePoses: p.probes.map((q) => ({ a1Deg: q[0], a2Deg: q[1], a3Deg: q[2], a4Deg: q[3], a5Deg: q[4], a6Deg: q[5] })),
    });
    state.blocked = r.newlyBlocked.map((k) => p.probes[k]);
    emit("blocked");
    const axes = state.map ? [state.map.xAxis, state.map.yAxis] : undefined;
    fill(
      box(),
      h("h3", {}, p.summary),
      h(
        "p",
        { id: "dry-run-summary" },
        r.newlyBlocked.length === 0
          ? `Dry run: none of the ${p.probes.length} probe poses becomes blocked.`
          : `Dry run: ${r.newlyBlocked.length} of ${p.probes.length} probe poses become blocked (magenta × on the map).`,
      ),
      r.newlyBlocked.length
        ? h("ul", { id: "blocked-list", class: "blocked" }, ...state.blocked.slice(0, 12).map((q) => h("li", {}, poseText(q, axes))), r.newlyBlocked.length > 12 ? h("li", { class: "muted" }, `… and ${r.newlyBlocked.length - 12} more`) : "")
        : "",
      h("p", { class: "muted" }, `obstacles ${r.etagBefore.slice(0, 8)} → ${r.etagAfter.slice(0, 8)}`),
      h("div", { class: "row" }, h("button", { id: "edit-apply", class: "primary", onclick: () => void apply() }, "Apply"), h("button", { id: "edit-cancel", onclick: cancel }, "Cancel")),
    );
  } catch (e) {
    if (codeOf(e) === Code.FailedPrecondition) return conflict(e);
    fill(box(), h("h3", {}, p.summary), refusal(e), h("div", { class: "row" }, h("button", { id: "edit-retry", onclick: () => void dryRun() }, "Dry run again"), h("button", { id: "edit-cancel", onclick: cancel }, "Cancel")));
  }
}

async function apply(): Promise<void> {
  const p = current;
  if (!p) return;
  try {
    const r = await guard.updateObstacles({
      ops: p.ops,
      expectedEtag: p.etag ?? "",
      requestId: crypto.randomUUID(),
    });
    current = null;
    state.blocked = [];
    state.preview = undefined;
    state.proposed = [];
    emit("blocked");
    fill(box(), h("h3", {}, p.summary), h("p", { id: "edit-applied", class: "ok-text" }, `Applied: obstacles v${r.obstaclesVersion} (${r.etagAfter.slice(0, 8)}). The road map rebuilds in the background; the map follows when it is done.`));
    emit("changed");
  } catch (e) {
    if (codeOf(e) === Code.FailedPrecondition) return conflict(e);
    fill(box(), h("h3", {}, p.summary), refusal(e), h("div", { class: "row" }, h("button", { id: "edit-retry", onclick: () => void dryRun() }, "Dry run again"), h("button", { id: "edit-cancel", onclick: cancel }, "Cancel")));
  }
}

/** Someone else changed the obstacles: show their change, refresh, ask again. */
async function conflict(e: unknown): Promise<void> {
  const p = current;
  if (!p) return;
  emit("changed");
  let other: HTMLElement = h("p", {}, errorText(e));
  try {
    const log = await guard.getAuditLog({ limit: 20 });
    const since = log.entries.filter((x) => x.etagBefore === p.etag || x.obstaclesVersion > (state.obstacles?.versions?.obstaclesVersion ?? 0n));
    const shown = since.length ? since : log.entries.slice(-1);
    other = h(
      "ul",
      { id: "conflict-changes" },
      ...shown.map((x) => h("li", {}, `${new Date(x.timeUnixS * 1000).toLocaleString()}: ${x.actor} — ${x.ops.join("; ")} (v${x.obstaclesVersion})`)),
    );
  } catch {
    /* the error text above is enough */
  }
  fill(
    box(),
    h("h3", {}, p.summary),
    h("p", { class: "error", id: "edit-conflict" }, "The obstacles changed since this dry run. The other change:"),
    other,
    h("div", { class: "row" }, h("button", { id: "edit-retry", class: "primary", onclick: () => void dryRun() }, "Dry run again on the new list"), h("button", { id: "edit-cancel", onclick: cancel }, "Cancel")),
  );
}

function cancel(): void {
  current = null;
  state.blocked = [];
  state.preview = undefined;
  state.proposed = [];
  emit("blocked");
  emit("scene");
  box().hidden = true;
}
