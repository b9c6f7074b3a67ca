// Bundles the console into dist/ with esbuild: app.js (the page) and view3d.js (three.js,
// loaded on demand), plus index.html and app.css. Deterministic: the same sources and
// package-lock.json give the same bytes (CI checks that dist/ is fresh).
// Usage: node build.mjs [OUT_DIR]   (default: dist)
import { build } from "esbuild";
import { copyFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";

const out = process.argv[2] ?? "dist";
mkdirSync(out, { recursive: true });
const common = {
  bundle: true,
  minify: true,
  format: "esm",
  target: "es2022",
  legalComments: "none",
  logLevel: "warning",
  charset: "utf8",
};
await build({ ...common, entryPoints: ["src/main.ts"], outfile: join(out, "app.js"), external: ["./view3d.js"] });
await build({ ...common, entryPoints: ["src/view3d.ts"], outfile: join(out, "view3d.js") });
for (const f of ["index.html", "app.css"]) copyFileSync(f, join(out, f));
