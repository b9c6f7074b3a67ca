// The obstacles panel: the list, and forms to add (box / cylinder / sphere / capsule),
// nudge by a typed delta, replace and remove. Every edit goes through the dry run (edit.ts).

import type { MessageInitShape } from "@bufbuild/protobuf";
import { byId, fill, h, numField, numValue } from "./dom";
import { metres, num } from "./format";
import type { Obstacle, ObstacleSchema } from "./gen/tasguard/v1/guard_pb";
import { propose } from "./edit";
import { emit, on, state } from "./state";

type ObstacleInit = MessageInitShape<typeof ObstacleSchema>;
type Kind = "box" | "cylinder" | "sphere" | "capsule";

const FIELDS: Record<Kind, [string, string, number][]> = {
  box: [["cx", "centre x (m)", 0], ["cy", "centre y (m)", 0], ["cz", "centre z (m)", 0.5], ["sx", "size x (m)", 0.5], ["sy", "size y (m)", 0.5], ["sz", "size z (m)", 1], ["yaw", "yaw (deg)", 0]],
  cylinder: [["cx", "base x (m)", 0], ["cy", "base y (m)", 0], ["cz", "base z (m)", 0], ["r", "radius (m)", 0.3], ["hgt", "height (m)", 1.5]],
  sphere: [["cx", "centre x (m)", 0], ["cy", "centre y (m)", 0], ["cz", "centre z (m)", 0.5], ["r", "radius (m)", 0.3]],
  capsule: [["cx", "end A x (m)", 0], ["cy", "end A y (m)", 0], ["cz", "end A z (m)", 0.3], ["bx", "end B x (m)", 1], ["by", "end B y (m)", 0], ["bz", "end B z (m)", 0.3], ["r", "radius (m)", 0.2]],
};

function kindOf(o: Obstacle): Kind {
  return (o.shape.case ?? "box") as Kind;
}

/** Form values of an existing obstacle (for replace). */
function valuesOf(o: Obstacle): Record<string, number> {
  const s = o.shape;
  switch (s.case) {
    case "box":
      return { cx: s.value.center?.xM ?? 0, cy: s.value.center?.yM ?? 0, cz: s.value.center?.zM ?? 0, sx: s.value.size?.xM ?? 0, sy: s.value.size?.yM ?? 0, sz: s.value.size?.zM ?? 0, yaw: s.value.yawDeg };
    case "cylinder":
      return { cx: s.value.base?.xM ?? 0, cy: s.value.base?.yM ?? 0, cz: s.value.base?.zM ?? 0, r: s.value.radiusM, hgt: s.value.heightM };
    case "sphere":
      return { cx: s.value.center?.xM ?? 0, cy: s.value.center?.yM ?? 0, cz: s.value.center?.zM ?? 0, r: s.value.radiusM };
    case "capsule":
      return { cx: s.value.a?.xM ?? 0, cy: s.value.a?.yM ?? 0, cz: s.value.a?.zM ?? 0, bx: s.value.b?.xM ?? 0, by: s.value.b?.yM ?? 0, bz: s.value.b?.zM ?? 0, r: s.value.radiusM };
    default:
      return {};
  }
}

function describe(o: Obstacle): [string, string] {
  const s = o.shape;
  const v = (p?: { xM: number; yM: number; zM: number }) => (p ? `(${num(p.xM)}, ${num(p.yM)}, ${num(p.zM)})` : "–");
  switch (s.case) {
    case "box":
      return [`box ${num(s.value.size?.xM)} × ${num(s.value.size?.yM)} × ${num(s.value.size?.zM)} m${s.value.yawDeg ? `, yaw ${num(s.value.yawDeg, 1)}°` : ""}`, v(s.value.center)];
    case "cylinder":
      return [`cylinder r ${metres(s.value.radiusM)}, h ${metres(s.value.heightM)}`, v(s.value.base)];
    case "sphere":
      return [`sphere r ${metres(s.value.radiusM)}`, v(s.value.center)];
    case "capsule":
      return [`capsule r ${metres(s.value.radiusM)}`, `${v(s.value.a)} → ${v(s.value.b)}`];
    default:
      return ["?", "–"];
  }
}

/** The obstacle described by the form, or an error naming the field. */
function fromForm(): ObstacleInit | string {
  const kind = byId<HTMLSelectElement>("obst-kind").value as Kind;
  const name = byId<HTMLInputElement>("obst-name").value.trim();
  if (!name) return "Give the obstacle a name.";
  const v: Record<string, number> = {};
  for (const [k, label] of FIELDS[kind]) {
    v[k] = numValue(`obst-${k}`);
    if (!Number.isFinite(v[k])) return `${label}: give a number.`;
  }
  const paddingM = Number.isFinite(numValue("obst-pad")) ? numValue("obst-pad") : 0;
  const p = (x: number, y: number, z: number) => ({ xM: x, yM: y, zM: z });
  const shape: ObstacleInit["shape"] =
    kind === "box"
      ? { case: "box", value: { center: p(v.cx, v.cy, v.cz), size: p(v.sx, v.sy, v.sz), yawDeg: v.yaw } }
      : kind === "cylinder"
        ? { case: "cylinder", value: { base: p(v.cx, v.cy, v.cz), radiusM: v.r, heightM: v.hgt } }
        : kind === "sphere"
          ? { case: "sphere", value: { center: p(v.cx, v.cy, v.cz), radiusM: v.r } }
          : { case: "capsule", value: { a: p(v.cx, v.cy, v.cz), b: p(v.bx, v.by, v.bz), radiusM: v.r } };
  return { name, paddingM, shape };
}

let editing: string | null = null;

function shapeFields(kind: Kind, values: Record<string, number> = {}): void {
  fill(byId("obst-fields"), ...FIELDS[kind].map(([k, label, d]) => numField(`obst-${k}`, label, values[k] ?? d)));
}

function openForm(o?: Obstacle): void {
  editing = o?.name ?? null;
  byId("obst-form-title").textContent = o ? `Replace '${o.name}'` : "Add an obstacle";
  byId<HTMLInputElement>("obst-name").value = o?.name ?? "";
  byId<HTMLInputElement>("obst-pad").value = String(o?.paddingM ?? 0.05);
  const kind = o ? kindOf(o) : (byId<HTMLSelectElement>("obst-kind").value as Kind);
  byId<HTMLSelectElement>("obst-kind").value = kind;
  shapeFields(kind, o ? valuesOf(o) : {});
  byId("obst-submit").textContent = o ? "Dry run replace" : "Dry run add";
}

function submit(): void {
  const o = fromForm();
  if (typeof o === "string") {
    fill(byId("obst-form-error"), o);
    return;
  }
  fill(byId("obst-form-error"));
  if (editing) void propose([{ op: { case: "replace", value: { name: editing, obstacle: o } } }], `Replace '${editing}'`);
  else void propose([{ op: { case: "add", value: o } }], `Add '${o.name}'`);
}

export function proposeMove(name: string, dx: number, dy: number, dz = 0): void {
  void propose([{ op: { case: "move", value: { name, delta: { xM: dx, yM: dy, zM: dz } } } }], `Move '${name}' by (${num(dx)}, ${num(dy)}, ${num(dz)}) m`);
}

function renderList(): void {
  const list = state.obstacles?.obstacles ?? [];
  fill(
    byId("obst-list"),
    h(
      "table",
      { class: "data", id: "obst-table" },
      h("thead", {}, h("tr", {}, h("th", {}, "name"), h("th", {}, "shape"), h("th", {}, "position (m)"), h("th", {}, "padding"), h("th", {}, "nudge Δx Δy Δz (m)"), h("th", {}, ""))),
      h(
        "tbody",
        {},
        ...list.map((o) => {
          const [shape, where] = describe(o);
          const id = o.name.replace(/[^A-Za-z0-9_-]/g, "_");
          const nudge = ["dx", "dy", "dz"].map((k) => h("input", { id: `nudge-${id}-${k}`, type: "number", step: "0.05", value: "0", class: "tiny", title: `${k} (m)` }));
          return h(
            "tr",
            { class: o.name === state.selected ? "selected" : "", dataset: { name: o.name }, onclick: () => select(o.name) },
            h("td", {}, h("b", {}, o.name)),
            h("td", {}, shape),
            h("td", {}, where),
            h("td", {}, metres(o.paddingM)),
            h(
              "td",
              { class: "nowrap" },
              ...nudge,
              h("button", { class: "small", onclick: () => proposeMove(o.name, Number(nudge[0].value), Number(nudge[1].value), Number(nudge[2].value)) }, "Move"),
            ),
            h(
              "td",
              { class: "nowrap" },
              h("button", { class: "small", onclick: () => openForm(o) }, "Replace…"),
              h("button", { class: "small danger", onclick: () => void propose([{ op: { case: "remove", value: o.name } }], `Remove '${o.name}'`) }, "Remove"),
            ),
          );
        }),
      ),
    ),
  );
}

function select(name: string): void {
  state.selected = name;
  emit("selected");
}

export function initObstacles(): void {
  fill(
    byId("obst-form"),
    h("h3", { id: "obst-form-title" }, "Add an obstacle"),
    h(
      "div",
      { class: "row" },
      h("label", { class: "field" }, h("span", {}, "name"), h("input", { id: "obst-name", placeholder: "e.g. magnet" })),
      h(
        "label",
        { class: "field" },
        h("span", {}, "shape"),
        h("select", { id: "obst-kind" }, ...(["box", "cylinder", "sphere", "capsule"] as Kind[]).map((k) => h("option", { value: k }, k))),
      ),
      numField("obst-pad", "padding (m)", 0.05),
    ),
    h("div", { class: "row", id: "obst-fields" }),
    h("div", { class: "row" }, h("button", { id: "obst-submit", class: "primary", onclick: submit }, "Dry run add"), h("button", { class: "small", onclick: () => openForm() }, "New"), h("span", { class: "error", id: "obst-form-error" })),
  );
  byId("obst-kind").addEventListener("change", () => shapeFields(byId<HTMLSelectElement>("obst-kind").value as Kind));
  openForm();
  on("obstacles", renderList);
  on("selected", renderList);
}
