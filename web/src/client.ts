// The one connection to the daemon: gRPC-web to tasguard.v1.GuardService on this page's own
// origin. The bearer token lives in this module's memory only: never in the URL, cookies,
// localStorage or sessionStorage; a reload forgets it.

import { Code, ConnectError, createClient, type Interceptor } from "@connectrpc/connect";
import { createGrpcWebTransport } from "@connectrpc/connect-web";
import { GuardService } from "./gen/tasguard/v1/guard_pb";

let token: string | null = null;

export function setToken(t: string | null): void {
  const v = t?.trim() ?? "";
  token = v === "" ? null : v;
}

export function hasToken(): boolean {
  return token !== null;
}

/** Calls that change the daemon carry the token; reads never do. */
const MUTATING = new Set(["UpdateObstacles"]);

const withToken: Interceptor = (next) => async (req) => {
  if (token !== null && MUTATING.has(req.method.name)) {
    req.header.set("authorization", `Bearer ${token}`);
  }
  return next(req);
};

const transport = createGrpcWebTransport({
  baseUrl: window.location.origin,
  useBinaryFormat: true,
  interceptors: [withToken],
});

export const guard = createClient(GuardService, transport);

/** gRPC status names as the daemon's documentation writes them. */
const NAMES: Record<number, string> = {
  [Code.Canceled]: "CANCELLED",
  [Code.Unknown]: "UNKNOWN",
  [Code.InvalidArgument]: "INVALID_ARGUMENT",
  [Code.DeadlineExceeded]: "DEADLINE_EXCEEDED",
  [Code.NotFound]: "NOT_FOUND",
  [Code.AlreadyExists]: "ALREADY_EXISTS",
  [Code.PermissionDenied]: "PERMISSION_DENIED",
  [Code.ResourceExhausted]: "RESOURCE_EXHAUSTED",
  [Code.FailedPrecondition]: "FAILED_PRECONDITION",
  [Code.Aborted]: "ABORTED",
  [Code.OutOfRange]: "OUT_OF_RANGE",
  [Code.Unimplemented]: "UNIMPLEMENTED",
  [Code.Internal]: "INTERNAL",
  [Code.Unavailable]: "UNAVAILABLE",
  [Code.DataLoss]: "DATA_LOSS",
  [Code.Unauthenticated]: "UNAUTHENTICATED",
};

export function codeOf(e: unknown): Code | undefined {
  return e instanceof ConnectError ? e.code : undefined;
}

/** "PERMISSION_DENIED: the bearer token is not valid" for a failed call. */
export function errorText(e: unknown): string {
  if (e instanceof ConnectError) {
    const name = NAMES[e.code] ?? `code ${e.code}`;
    return `${name}: ${e.rawMessage || "no message"}`;
  }
  return e instanceof Error ? e.message : String(e);
}

export { Code };
