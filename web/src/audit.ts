// The audit view: who changed the obstacles, what, and when (GetAuditLog).

import { errorText, guard } from "./client";
import { byId, fill, h } from "./dom";
import { on } from "./state";

export async function loadAudit(): Promise<void> {
  const el = byId("audit-list");
  try {
    const r = await guard.getAuditLog({ limit: 200 });
    const rows = r.entries.slice().reverse();
    fill(
      el,
      h("p", { class: "muted" }, `${r.total} accepted update${r.total === 1 ? "" : "s"} in the trail; the newest ${rows.length} first.`),
      h(
        "table",
        { class: "data", id: "audit-table" },
        h("thead", {}, h("tr", {}, h("th", {}, "when"), h("th", {}, "who"), h("th", {}, "what"), h("th", {}, "version"), h("th", {}, "etag"))),
        h(
          "tbody",
          {},
          ...rows.map((e) =>
            h(
              "tr",
              {},
              h("td", { class: "nowrap", title: e.time }, new Date(e.timeUnixS * 1000).toLocaleString()),
              h("td", {}, e.actor),
              h("td", {}, e.ops.join("; ")),
              h("td", {}, `v${e.obstaclesVersion}`),
              h("td", {}, h("code", {}, `${e.etagBefore.slice(0, 8)} → ${e.etagAfter.slice(0, 8)}`)),
            ),
          ),
        ),
      ),
    );
  } catch (e) {
    fill(el, h("p", { class: "error" }, errorText(e)));
  }
}

export function initAudit(): void {
  on("audit", () => void loadAudit());
}
