// Validates a glTF file with the Khronos glTF-Validator; prints the report's counts and messages as JSON.
const validator = require('gltf-validator');
const fs = require('fs');
const file = process.argv[2];
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), { uri: file, maxIssues: 200 })
  .then((r) => {
    const i = r.issues;
    console.log(JSON.stringify({
      errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, hints: i.numHints,
      messages: i.messages.map((m) => `${m.code} at ${m.pointer}: ${m.message}`),
    }));
  })
  .catch((e) => { console.error(String(e)); process.exit(1); });
