// The status bar: live from WatchEvents, with a GetStatus heartbeat so a silent or dead
// daemon shows as disconnected within a few seconds. Reconnects by itself.

import { guard, errorText, hasToken, setToken } from "./client";
import { byId, fill, h } from "./dom";
import { age } from "./format";
import { RebuildState, type GetStatusResponse } from "./gen/tasguard/v1/guard_pb";
import { emit, state } from "./state";

const HEARTBEAT_MS = 2000;
const HEARTBEAT_TIMEOUT_MS = 1500;

let lastError = "";
let stream: AbortController | null = null;

function setStatus(s: GetStatusResponse): void {
  state.status = s;
  state.statusAt = performance.now();
  render();
  emit("status");
}

function connected(): void {
  if (!state.connected) {
    state.connected = true;
    lastError = "";
    render();
    emit("connection");
  }
}

function disconnected(why: string): void {
  lastError = why;
  if (state.connected) {
    state.connected = false;
    stream?.abort();
    emit("connection");
  }
  render();
}

async function refresh(): Promise<void> {
  try {
    setStatus(await guard.getStatus({}, { timeoutMs: HEARTBEAT_TIMEOUT_MS }));
    connected();
  } catch (e) {
    disconnected(errorText(e));
  }
}

const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));

async function watch(): Promise<void> {
  for (;;) {
    stream = new AbortController();
    try {
      for await (const ev of guard.watchEvents({}, { signal: stream.signal })) {
        const e = ev.event;
        switch (e.case) {
          case "status":
            setStatus(e.value);
            connected();
            break;
          case "obstaclesChanged":
            emit("changed");
            emit("audit");
            void refresh();
            break;
          case "rebuildStarted":
            if (state.status) state.status.rebuildState = RebuildState.BUILDING;
            render();
            break;
          case "rebuildFinished":
          case "rebuildFailed":
            await refresh();
            emit("rebuilt");
            break;
          default:
            break;
        }
      }
      disconnected("the daemon closed the event stream");
    } catch (e) {
      disconnected(errorText(e));
    }
    await sleep(state.connected ? 200 : 1000);
  }
}

function pill(text: string, cls: string, id: string): HTMLElement {
  return h("span", { class: `pill ${cls}`, id }, text);
}

function render(): void {
  const s = state.status;
  const bar = byId("status-fields");
  const conn = state.connected
    ? pill("connected", "ok", "conn")
    : pill("disconnected", "bad", "conn");
  if (!s) {
    fill(bar, conn, h("span", { class: "muted" }, state.connected ? "loading…" : lastError));
    return;
  }
  const v = s.versions;
  const serving = !state.connected
    ? pill("NO ANSWER", "bad", "serving")
    : s.serving
      ? pill("SERVING", "ok", "serving")
      : pill("NOT SERVING", "warn", "serving");
  const rebuild =
    s.rebuildState === RebuildState.BUILDING
      ? pill("rebuilding", "warn", "rebuild")
      : s.rebuildState === RebuildState.FAILED
        ? pill("rebuild failed", "bad", "rebuild")
        : pill("map current", "ok", "rebuild");
  const outdated = v && v.roadmapObstaclesVersion < v.obstaclesVersion;
  const mapAge = s.roadmapAgeS + (performance.now() - state.statusAt) / 1000;
  fill(
    bar,
    conn,
    serving,
    h("span", { class: "field-kv", id: "instrument" }, h("b", {}, s.instrument)),
    h(
      "span",
      { class: "field-kv", title: `obstacle etag ${v?.obstaclesEtag ?? ""}` },
      "obstacles ",
      h("b", { id: "obstacles-version" }, `v${v?.obstaclesVersion ?? 0n}`),
      ` (${s.obstacleCount}) `,
      h("code", {}, (v?.obstaclesEtag ?? "").slice(0, 8)),
    ),
    h(
      "span",
      { class: "field-kv" },
      "road map ",
      h("b", { id: "roadmap-version" }, `v${v?.roadmapVersion ?? 0n}`),
      ` from obstacles v${v?.roadmapObstaclesVersion ?? 0n}`,
      outdated ? h("span", { class: "warn-text" }, " (older than the obstacles)") : "",
    ),
    rebuild,
    h("span", { class: "field-kv", id: "map-age" }, `map age ${age(mapAge)}`),
    s.rebuildError ? h("span", { class: "bad-text", id: "rebuild-error" }, `last error: ${s.rebuildError}`) : "",
    !state.connected ? h("span", { class: "bad-text", id: "conn-error" }, lastError) : "",
  );
}

function renderToken(): void {
  const box = byId("token");
  if (hasToken()) {
    fill(
      box,
      h("span", { id: "token-state", class: "pill ok" }, "edits unlocked"),
      h(
        "button",
        {
          id: "token-lock",
          class: "small",
          title: "Forget the token (it is kept in this tab's memory only)",
          onclick: () => {
            setToken(null);
            renderToken();
          },
        },
        "Lock",
      ),
    );
    return;
  }
  const input = h("input", {
    id: "token-input",
    type: "password",
    placeholder: "bearer token",
    autocomplete: "off",
    spellcheck: "false",
  });
  const unlock = () => {
    setToken(input.value);
    input.value = "";
    renderToken();
  };
  input.addEventListener("keydown", (e) => {
    if (e.key === "Enter") unlock();
  });
  fill(
    box,
    h("span", { id: "token-state", class: "pill muted" }, "read only"),
    input,
    h("button", { id: "token-unlock", class: "small", onclick: unlock, title: "Kept in memory for this tab only: never stored, never in the URL" }, "Unlock edits"),
  );
}

export function startStatus(): void {
  render();
  renderToken();
  void refresh();
  void watch();
  setInterval(() => void refresh(), HEARTBEAT_MS);
}
