#!/usr/bin/env bash
# Builds the operator console: npm ci (versions pinned by package-lock.json), TypeScript
# messages from ../proto (protoc-gen-es through buf), a type check, then esbuild into dist/.
# The daemon embeds dist/ (src/console.rs); commit src/gen and dist after running this.
# Usage: web/build.sh
set -euo pipefail
cd "$(dirname "$0")"
if ! npm ls --silent >/dev/null 2>&1; then
  npm ci --no-audit --no-fund
fi
npx buf generate ../proto --template buf.gen.yaml
npx tsc --noEmit -p .
node build.mjs dist
