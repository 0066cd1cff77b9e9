#!/usr/bin/env node
// Validate one glTF file (.glb or .gltf) with the Khronos glTF-Validator and print its report as
// JSON on stdout. The validator is the npm package `gltf-validator`, installed by .ci/run into
// tests/.node (override with GLTF_VALIDATOR=/path/to/node_modules/gltf-validator).
// Exit status: 0 when the report has no errors, 1 when it has, 2 when the file cannot be read.
'use strict';
const fs = require('fs');
const path = require('path');

const modulePath = process.env.GLTF_VALIDATOR ||
  path.join(__dirname, '.node', 'node_modules', 'gltf-validator');
const validator = require(modulePath);

const file = process.argv[2];
if (!file) {
  console.error('usage: node gltf_validate.cjs FILE.glb|FILE.gltf');
  process.exit(2);
}
let data;
try {
  data = new Uint8Array(fs.readFileSync(file));
} catch (e) {
  console.error(`cannot read ${file}: ${e.message}`);
  process.exit(2);
}
validator.validateBytes(data, {
  uri: path.basename(file),
  maxIssues: 0,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)),
      (err, buf) => (err ? reject(err.toString()) : resolve(new Uint8Array(buf))));
  }),
}).then((report) => {
  process.stdout.write(JSON.stringify(report, null, 1) + '\n');
  process.exit(report.issues.numErrors > 0 ? 1 : 0);
}, (err) => {
  console.error(`validation failed: ${err}`);
  process.exit(2);
});
