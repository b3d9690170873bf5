// Runs the Khronos glTF validator (npm gltf-validator) on one file and
// prints its issue summary as JSON: node validate_gltf.js MODULE_DIR FILE
const fs = require('fs');
const validator = require(process.argv[2]);
const file = process.argv[3];
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), {uri: file})
  .then((report) => {
    const i = report.issues;
    console.log(JSON.stringify({
      numErrors: i.numErrors, numWarnings: i.numWarnings,
      messages: i.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`)
    }));
  })
  .catch((e) => { console.error(String(e)); process.exit(2); });
