// Validate one glTF/GLB file with the Khronos glTF-Validator; print its JSON report.
// Usage: node validate.js FILE.glb   (exit 0 when the report has no errors and no warnings)
const fs = require("fs");
const validator = require("gltf-validator");
const file = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(bytes, { maxIssues: 100 }).then((report) => {
  console.log(JSON.stringify(report, null, 1));
  const issues = report.issues;
  process.exit(issues.numErrors === 0 && issues.numWarnings === 0 ? 0 : 1);
}, (error) => {
  console.error(error);
  process.exit(2);
});
