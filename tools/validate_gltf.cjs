// Runs the Khronos glTF validator on one file and prints its report summary as JSON.
// Usage: NODE_PATH=.ci/node/node_modules node tools/validate_gltf.cjs FILE.glb
const fs = require('fs');
const validator = require('gltf-validator');
const file = process.argv[2];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 100 })
  .then((r) => {
    console.log(JSON.stringify({
      errors: r.issues.numErrors,
      warnings: r.issues.numWarnings,
      infos: r.issues.numInfos,
      messages: r.issues.messages.filter((m) => m.severity <= 1),
    }));
  })
  .catch((e) => { console.error(String(e)); process.exit(2); });
