#!/usr/bin/env bash
# Validates glTF 2.0 files (.glb or .gltf) with the Khronos glTF-Validator, the npm package
# `gltf-validator` run under Node. CI calls it (through crates/fba-formats/tests/gltf.rs) on a GLB
# that fba writes, so that a file any glTF loader would reject fails the build.
#
# Usage: scripts/validate_gltf.sh FILE...
#
# The package is installed on first use into $GLTF_VALIDATOR_DIR (default: target/gltf-validator
# of this repository, which git ignores) with `npm install --prefix DIR gltf-validator`. For each
# file the report's summary is printed (errors, warnings, infos, hints, and every error and
# warning message with its JSON pointer). Exit status: 0 when no file has an error, 1 when some
# file has one, 2 when Node, npm or the package is unavailable or the arguments are wrong.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
dir="${GLTF_VALIDATOR_DIR:-$root/target/gltf-validator}"

if [ "$#" -eq 0 ]; then
    echo "usage: $0 FILE..." >&2
    exit 2
fi
for tool in node npm; do
    if ! command -v "$tool" >/dev/null 2>&1; then
        echo "validate_gltf: $tool is not installed" >&2
        exit 2
    fi
done

if [ ! -f "$dir/node_modules/gltf-validator/package.json" ]; then
    echo "validate_gltf: installing the npm package gltf-validator into $dir" >&2
    mkdir -p "$dir"
    if ! npm install --prefix "$dir" --no-audit --no-fund --loglevel=error gltf-validator >&2; then
        echo "validate_gltf: npm install gltf-validator failed" >&2
        exit 2
    fi
fi

NODE_PATH="$dir/node_modules" exec node - "$@" <<'JS'
const fs = require("fs");
const path = require("path");
let validator;
try {
  validator = require("gltf-validator");
} catch (e) {
  console.error(`validate_gltf: cannot load gltf-validator: ${e.message}`);
  process.exit(2);
}

async function validate(file) {
  const bytes = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0, // no limit
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  const i = report.issues;
  console.log(
    `${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ` +
      `${i.numHints} hints (validator ${report.validatorVersion})`);
  for (const m of i.messages) {
    if (m.severity <= 1) {
      const kind = m.severity === 0 ? "error" : "warning";
      console.log(`  ${kind} ${m.code} at ${m.pointer || m.offset || "?"}: ${m.message}`);
    }
  }
  if (report.info) {
    const s = report.info;
    console.log(
      `  ${s.totalVertexCount ?? "?"} vertices, ${s.totalTriangleCount ?? "?"} triangles, ` +
        `${s.animationCount ?? "?"} animations, skins: ${s.hasSkins ? "yes" : "no"}`);
  }
  return i.numErrors;
}

(async () => {
  let failed = 0;
  for (const file of process.argv.slice(2)) {
    try {
      if ((await validate(file)) > 0) failed++;
    } catch (e) {
      console.log(`${file}: could not be validated: ${e}`);
      failed++;
    }
  }
  process.exit(failed > 0 ? 1 : 0);
})();
JS
