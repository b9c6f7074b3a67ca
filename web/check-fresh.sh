#!/usr/bin/env bash
# CI: the committed TypeScript messages (src/gen) and bundle (dist) are what the proto and the
# sources give now, with the pinned packages. Exits 1 naming what is stale.
set -euo pipefail
cd "$(dirname "$0")"
npm ci --no-audit --no-fund --loglevel=error
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
npx buf generate ../proto --template buf.gen.yaml --output "$tmp"
if ! diff -r "$tmp/src/gen" src/gen; then
  echo "web/src/gen is stale: run web/build.sh and commit web/src/gen and web/dist" >&2
  exit 1
fi
npx tsc --noEmit -p .
node build.mjs "$tmp/dist"
if ! diff -r "$tmp/dist" dist >/dev/null; then
  diff -rq "$tmp/dist" dist >&2 || true
  echo "web/dist is stale: run web/build.sh and commit web/dist" >&2
  exit 1
fi
echo "web console bundle is fresh"
