// Runs the Khronos glTF Validator (npm package gltf-validator, installed by scripts/setup.sh into BUILD/node-tools)
// on glTF/GLB files, prints each report's summary and every message, and exits non-zero on any error, or when the
// validator itself cannot be found (a missing tool must fail the test, not skip it).
// Usage: node validate_gltf.mjs VALIDATOR_DIR FILE.glb...
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

const [validatorDir, ...files] = process.argv.slice(2);
if (!validatorDir || files.length === 0) {
  console.error('usage: node validate_gltf.mjs VALIDATOR_DIR FILE.glb...');
  process.exit(2);
}
if (!fs.existsSync(path.join(validatorDir, 'package.json'))) {
  console.error(`validate_gltf: the Khronos glTF Validator is not installed at ${validatorDir}; ` +
                `run scripts/setup.sh (npm install --prefix BUILD/node-tools gltf-validator)`);
  process.exit(2);
}
const validator = createRequire(import.meta.url)(path.resolve(validatorDir));
const severities = ['error', 'warning', 'info', 'hint'];
let failed = false;
for (const file of files) {
  let report;
  try {
    report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)),
                                           { uri: path.basename(file), maxIssues: 0, writeTimestamp: false });
  } catch (e) {
    console.error(`${file}: the validator could not read it: ${e}`);
    failed = true;
    continue;
  }
  const issues = report.issues;
  const info = report.info || {};
  console.log(`${file}: glTF Validator ${report.validatorVersion}: ${issues.numErrors} errors, ` +
              `${issues.numWarnings} warnings, ${issues.numInfos} infos, ${issues.numHints} hints ` +
              `(${info.drawCallCount ?? '?'} draw calls, ${info.totalVertexCount ?? '?'} vertices, ` +
              `${info.animationCount ?? '?'} animations, morph targets: ${info.hasMorphTargets ?? '?'})`);
  for (const m of issues.messages) {
    console.log(`  ${severities[m.severity] ?? m.severity} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  }
  if (issues.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
