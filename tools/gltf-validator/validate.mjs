// Validates glTF files with Khronos' validator and prints one JSON object: for each path, the
// numbers of errors, warnings, infos and hints and the messages of the errors and warnings.
//
//   node tools/gltf-validator/validate.mjs a.glb b.glb
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

const reports = {};
for (const path of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(path));
  const report = await validator.validateBytes(bytes, { maxIssues: 100 });
  const issues = report.issues;
  reports[path] = {
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    hints: issues.numHints,
    messages: issues.messages
      .filter((m) => m.severity <= 1)
      .map((m) => `${m.code} ${m.pointer ?? ""}: ${m.message}`),
  };
}
console.log(JSON.stringify(reports));
