// Bundle the page's JavaScript (src/, with three.js from npm) into the one minified file the
// Python package ships and inlines into every <module>.html: `npm install && npm run build`.
// Users never run this; the built file is committed.
import { build } from "esbuild";
import { readFileSync } from "node:fs";

const three = JSON.parse(readFileSync("node_modules/three/package.json", "utf8"));
await build({
  entryPoints: ["src/page.js"],
  bundle: true,
  minify: true,
  format: "iife",
  target: "es2020",
  legalComments: "none",
  banner: {
    js: `/* mperl 3-D page (web/src); includes three.js ${three.version}, MIT License, Copyright 2010-2025 Three.js Authors */`,
  },
  outfile: "../mperl_compiler/backends/page_assets/page.min.js",
});
