// Validates a .glb with the Khronos glTF validator (npm gltf-validator); prints its report's
// issue counts as JSON and exits 0 when it ran. Usage: node validate_gltf.js FILE.glb
const fs = require('fs');
const validator = require('gltf-validator');
const file = process.argv[2];
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 100 })
  .then((report) => {
    console.log(JSON.stringify({
      errors: report.issues.numErrors,
      warnings: report.issues.numWarnings,
      infos: report.issues.numInfos,
      messages: report.issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`),
    }));
  })
  .catch((e) => { console.error(String(e)); process.exit(2); });
